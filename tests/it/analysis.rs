//! Analytic values of the stability analysis: limits, flags, stable Δt.
