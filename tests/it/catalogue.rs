//! The conformance suite over the whole catalogue: tableau validity, order, R(z) against stepping.
