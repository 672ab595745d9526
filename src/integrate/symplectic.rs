//! Splitting methods for second-order motion ([`SplittingMethod`]): symplectic Euler (both
//! orderings), velocity Verlet, Forest–Ruth, Yoshida — any
//! [`SplittingScheme`](crate::scheme::SplittingScheme) of drift and kick coefficients, stepped
//! as a [`Method`] of the open trait by the one controller (frames, counters, step budget).
//!
//! The system says where its positions and velocities sit with [`System::partition`]
//! ([`Partition`]). A step of size `h` from `(t, x)` runs the scheme's pairs in order:
//!
//! * **drift** `cᵢ`: every position `xₑ += cᵢ h ẋₑ`, where `ẋ` is the velocity entry itself when
//!   [`Partition::rate_is_velocity`] (no evaluation), else the position entries of
//!   `v(t, x)` evaluated at the current velocities; the positions' time advances by `cᵢ h`;
//! * **kick** `dᵢ`: every other entry (velocities, and first-order extras such as a
//!   temperature) `yₑ += dᵢ h v(t_x, x)ₑ`, with `v` evaluated at the current positions and
//!   their time `t_x`.
//!
//! An evaluation is made only when its inputs changed since the last one: a kick after a kick
//! reuses the acceleration when it does not read the velocities
//! ([`Partition::acceleration_reads_velocity`] false), and the last kick of a step that
//! follows the last drift serves as the next step's first kick (first same as last: velocity
//! Verlet costs one evaluation per step). That reuse is checked, not assumed: it happens only
//! when the next step starts from the very state (bit for bit) and time (within a few ulps)
//! of the evaluation, so a state changed between steps (collisions, births) is evaluated again.
//!
//! Extras outside the position/velocity pairs are advanced by the kicks as Euler substeps
//! (first order for them: a splitting method is meant for the motion).
//!
//! ```
//! use stepwise::integrate::{Partition, Stepper, StepParams, System, SplittingMethod};
//! /// x'' = −x as the state [x, v].
//! struct Spring;
//! impl System for Spring {
//!     fn dim(&self) -> usize { 2 }
//!     fn velocity(&self, _t: f64, s: &[f64], out: &mut [f64]) { out[0] = s[1]; out[1] = -s[0]; }
//!     fn partition(&self) -> Option<Partition> { Some(Partition::mechanical(1)) }
//! }
//! let verlet = SplittingMethod::new(stepwise::scheme::verlet());
//! let mut st = Stepper::with_method(Box::new(verlet), StepParams::default()).unwrap();
//! let (mut t, mut x) = (0.0, vec![1.0, 0.0]);
//! for _ in 0..100 { st.step(&Spring, &mut t, &mut x, 0.1).unwrap(); }
//! assert!((x[0] - 10f64.cos()).abs() < 1e-2);
//! assert_eq!(st.stats().v_evaluations, 101); // one per step, plus the very first kick
//! ```

use super::explicit::all_finite;
use super::method::{Method, StepContext, StepFailure, StepReport, method_for};
use super::{Partition, System};
use crate::error::{SchemeError, StepError};
use crate::scheme::SplittingScheme;

/// A [`SplittingScheme`] stepped on a partitioned [`System`] (see the module docs).
#[derive(Debug, Clone)]
pub struct SplittingMethod {
    scheme: SplittingScheme,
    /// The latest evaluation of v.
    rate: Vec<f64>,
    /// The state at the start of the attempt (restored on failure).
    save: Vec<f64>,
    /// The state and time of the latest evaluation when it is reusable by the next step.
    cached: Option<f64>,
    cached_x: Vec<f64>,
}

impl SplittingMethod {
    /// The method for `scheme`.
    pub fn new(scheme: SplittingScheme) -> Self {
        Self {
            scheme,
            rate: Vec::new(),
            save: Vec::new(),
            cached: None,
            cached_x: Vec::new(),
        }
    }

    /// The scheme being stepped.
    pub fn splitting(&self) -> &SplittingScheme {
        &self.scheme
    }

    fn unsupported(&self, reason: String) -> StepFailure {
        StepFailure::Error(StepError::Unsupported {
            scheme: self.scheme.id().to_string(),
            reason,
        })
    }

    /// The partition, checked against the state's length.
    fn layout(&self, sys: &dyn System, n: usize) -> Result<Partition, StepFailure> {
        let Some(p) = sys.partition() else {
            return Err(self.unsupported(
                "a splitting method needs a second-order system (x' = v, v' = a): this system \
                 declares no position/velocity partition; use a Runge–Kutta scheme"
                    .to_string(),
            ));
        };
        let fits = p.block > 0
            && p.width > 0
            && n.is_multiple_of(p.block)
            && p.position + p.width <= p.block
            && p.velocity + p.width <= p.block
            && (p.position + p.width <= p.velocity || p.velocity + p.width <= p.position);
        if !fits {
            return Err(self.unsupported(format!(
                "the system's partition {p:?} does not fit its state of {n} entries \
                 (blocks of `block` entries with disjoint position and velocity ranges)"
            )));
        }
        Ok(p)
    }
}

/// Entries of `x` that are positions (`true`) in a partition's block.
fn is_position(p: &Partition, offset: usize) -> bool {
    (p.position..p.position + p.width).contains(&offset)
}

impl Method for SplittingMethod {
    fn id(&self) -> &str {
        self.scheme.id()
    }
    fn clone_box(&self) -> Box<dyn Method> {
        Box::new(self.clone())
    }
    fn resize(&mut self, n: usize) {
        self.rate = vec![0.0; n];
        self.save = vec![0.0; n];
        self.cached_x = vec![0.0; n];
        self.cached = None;
    }
    fn reset(&mut self) {
        self.cached = None;
    }
    fn try_step(
        &mut self,
        sys: &dyn System,
        ctx: &mut StepContext<'_>,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<StepReport, StepFailure> {
        let n = x.len();
        let p = self.layout(sys, n)?;
        if self.rate.len() != n {
            self.resize(n);
        }
        self.save.copy_from_slice(x);
        // Is the latest evaluation (from the previous step's last kick) at this very state?
        let near = |a: f64, b: f64| (a - b).abs() <= 8.0 * f64::EPSILON * (a.abs() + dt.abs());
        let reuse = matches!(self.cached, Some(tc) if near(tc, t)) && self.cached_x == *x;
        self.cached = None;
        // what the latest evaluation is still good for
        let mut drift_ok = reuse; // position rates: evaluated at the current velocities
        let mut kick_ok = reuse; // other rates: at the current positions (and velocities)
        let block = p.block;
        let kick_offsets: Vec<usize> = (0..block).filter(|&o| !is_position(&p, o)).collect();
        let (mut tx, mut drifted) = (t, 0.0);
        let restore = |x: &mut [f64], save: &[f64]| x.copy_from_slice(save);
        for (c, d) in self.scheme.pairs() {
            if c != 0.0 {
                if !p.rate_is_velocity && !drift_ok {
                    if !ctx.velocity(sys, tx, x, &mut self.rate) {
                        restore(x, &self.save);
                        return Err(StepFailure::NonFinite);
                    }
                    drift_ok = true; // (the kick rates go stale with the drift below)
                }
                let h = c * dt;
                for (b, blk) in x.chunks_exact_mut(block).enumerate() {
                    for k in 0..p.width {
                        let rate = if p.rate_is_velocity {
                            blk[p.velocity + k]
                        } else {
                            self.rate[b * block + p.position + k]
                        };
                        blk[p.position + k] += h * rate;
                    }
                }
                drifted += c;
                tx = if (drifted - 1.0).abs() <= 1e-12 {
                    t + dt
                } else {
                    t + drifted * dt
                };
                kick_ok = false;
            }
            if d != 0.0 {
                if !kick_ok && !ctx.velocity(sys, tx, x, &mut self.rate) {
                    restore(x, &self.save);
                    return Err(StepFailure::NonFinite);
                }
                let h = d * dt;
                for (blk, rate) in x.chunks_exact_mut(block).zip(self.rate.chunks_exact(block)) {
                    for &o in &kick_offsets {
                        blk[o] += h * rate[o];
                    }
                }
                drift_ok = false;
                kick_ok = !p.acceleration_reads_velocity;
            }
        }
        if !all_finite(x) {
            restore(x, &self.save);
            return Err(StepFailure::NonFinite);
        }
        if kick_ok && self.scheme.first_same_as_last() {
            self.cached = Some(tx);
            self.cached_x.copy_from_slice(x);
        }
        Ok(StepReport::default())
    }
}

/// The method named by `spec`: a splitting scheme (`verlet`, `forest-ruth`, …) or any catalogue
/// Runge–Kutta spec ([`by_spec`](crate::scheme::by_spec), then [`method_for`]).
///
/// ```
/// # use stepwise::integrate::method_by_spec;
/// assert_eq!(method_by_spec("leapfrog").unwrap().id(), "verlet");
/// assert_eq!(method_by_spec("rk4").unwrap().id(), "rk4");
/// assert!(method_by_spec("rk5").unwrap_err().to_string().contains("verlet"));
/// ```
pub fn method_by_spec(spec: &str) -> Result<Box<dyn Method>, SchemeError> {
    if let Some(s) = crate::scheme::splitting_by_id(spec) {
        return Ok(Box::new(SplittingMethod::new(s)));
    }
    match crate::scheme::by_spec(spec) {
        Ok(s) => Ok(method_for(&s)),
        Err(SchemeError::UnknownScheme { id, known }) => Err(SchemeError::UnknownScheme {
            id,
            known: format!("{known}; splitting: {}", crate::scheme::splitting_ids()),
        }),
        Err(e) => Err(e),
    }
}
