//! Time stepping to frame times: the lecture's "Example Time Stepping Algorithm".
//!
//! ```text
//! done = false
//! while not done:
//!     find good Δt                               (a DtPolicy)
//!     if t + Δt ≥ t_frame:       Δt = t_frame − t, done = true
//!     else if t + 1.5Δt ≥ t_frame: Δt = 0.5 (t_frame − t)
//!     process time step; t = t + Δt
//! write out frame data, continue to the next frame
//! ```
//! The landing step sets `t = t_frame` exactly (bit for bit), and the half-remainder rule
//! avoids a sliver step: with a constant good Δt no step is shorter than half the one before it,
//! except the landing on a frame.

use super::{Stepper, System};
use crate::analysis::StableDt;
use crate::error::StepError;

/// How the "good Δt" of the lecture's algorithm is found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DtPolicy {
    /// A fixed Δt (seconds).
    Constant(f64),
    /// A fraction of the frame interval: `FrameFraction(0.125)` is "1/8th of a frame".
    FrameFraction(f64),
    /// Stability-based: the Jacobian's spectrum bounded at the current state, the scheme's
    /// largest stable Δt along those rays, times [`StepParams::fudge`](super::StepParams::fudge).
    /// When every Δt is stable (an A-stable scheme on decaying modes) the step runs to the frame.
    ///
    /// The bound is taken at the start of each step, so it is the lecture's heuristic, not a
    /// guarantee: a nonlinear system whose Jacobian grows within a step (Van der Pol during a
    /// jump) can still go unstable, and eigenvalues with a positive real part (growing physics)
    /// are treated as if on the imaginary axis. Costs one v-evaluation and one Jacobian per step.
    Stable,
}

impl DtPolicy {
    /// Check the policy's number.
    pub fn validate(&self) -> Result<(), StepError> {
        match *self {
            DtPolicy::Constant(dt) if !(dt > 0.0 && dt.is_finite()) => Err(StepError::BadDt { dt }),
            DtPolicy::FrameFraction(f) if !(f > 0.0 && f.is_finite()) => {
                Err(StepError::BadFrames {
                    what: "frame fraction",
                    value: f,
                })
            }
            _ => Ok(()),
        }
    }
}

/// The lecture's clamp: the step to take from `t` towards `t_frame` when the good step is `dt`,
/// and whether it lands on the frame.
///
/// ```
/// # use stepwise::integrate::landing_dt;
/// assert_eq!(landing_dt(0.0, 1.0, 0.3), (0.3, false));
/// assert_eq!(landing_dt(0.6, 1.0, 0.3), (0.2, false)); // 0.6 + 0.45 ≥ 1: half the remainder
/// assert_eq!(landing_dt(0.8, 1.0, 0.3), (0.19999999999999996, true));
/// ```
pub fn landing_dt(t: f64, t_frame: f64, dt: f64) -> (f64, bool) {
    if t + dt >= t_frame {
        (t_frame - t, true)
    } else if t + 1.5 * dt >= t_frame {
        (0.5 * (t_frame - t), false)
    } else {
        (dt, false)
    }
}

/// The state at one frame time.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame number (0 is the initial state).
    pub index: usize,
    /// The frame time `t_0 + index · frame_dt`, hit exactly.
    pub t: f64,
    /// The state at `t`.
    pub x: Vec<f64>,
}

fn check_frames(frame_dt: f64, frames: usize) -> Result<(), StepError> {
    if !(frame_dt > 0.0 && frame_dt.is_finite()) {
        return Err(StepError::BadFrames {
            what: "frame interval",
            value: frame_dt,
        });
    }
    if frames == 0 {
        return Err(StepError::BadFrames {
            what: "frame count",
            value: 0.0,
        });
    }
    Ok(())
}

impl Stepper {
    /// The "good Δt" of `policy` at `(t, x)` for a frame of length `frame_dt` (the remainder to
    /// the frame when every Δt is stable).
    pub fn good_dt<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: f64,
        x: &[f64],
        t_frame: f64,
        frame_dt: f64,
        policy: DtPolicy,
    ) -> Result<f64, StepError> {
        policy.validate()?;
        Ok(match policy {
            DtPolicy::Constant(dt) => dt,
            DtPolicy::FrameFraction(f) => f * frame_dt,
            DtPolicy::Stable => match self.stable_dt(sys, t, x)? {
                StableDt::Finite { recommended, .. } => recommended,
                _ => t_frame - t,
            },
        })
    }

    /// Advance `(t, x)` to `t_frame` by the lecture's algorithm; returns the number of steps.
    /// On return `t == t_frame` exactly. `frame_dt` is the frame length used by
    /// [`DtPolicy::FrameFraction`].
    pub fn advance_to<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t: &mut f64,
        x: &mut [f64],
        t_frame: f64,
        frame_dt: f64,
        policy: DtPolicy,
    ) -> Result<u64, StepError> {
        if !t_frame.is_finite() {
            return Err(StepError::BadFrames {
                what: "frame time",
                value: t_frame,
            });
        }
        let mut steps = 0;
        let mut done = *t >= t_frame;
        while !done {
            let good = self.good_dt(sys, *t, x, t_frame, frame_dt, policy)?;
            let (dt, lands) = landing_dt(*t, t_frame, good);
            if *t + dt <= *t || dt.is_nan() {
                // Δt below the resolution of t: would loop forever
                return Err(StepError::BadDt { dt });
            }
            self.step(sys, t, x, dt)?;
            if lands {
                *t = t_frame;
                done = true;
            }
            steps += 1;
        }
        Ok(steps)
    }

    /// Step from `t0` through `frames` frames of length `frame_dt`, calling `on_frame(index, t,
    /// x)` at `t0` and at every frame time `t0 + k · frame_dt`. On error `x` holds the last good
    /// state.
    #[allow(clippy::too_many_arguments)]
    pub fn run_frames<S: System + ?Sized>(
        &mut self,
        sys: &S,
        t0: f64,
        x: &mut [f64],
        frame_dt: f64,
        frames: usize,
        policy: DtPolicy,
        mut on_frame: impl FnMut(usize, f64, &[f64]),
    ) -> Result<(), StepError> {
        check_frames(frame_dt, frames)?;
        policy.validate()?;
        let mut t = t0;
        on_frame(0, t, x);
        for k in 1..=frames {
            let t_frame = t0 + k as f64 * frame_dt;
            self.advance_to(sys, &mut t, x, t_frame, frame_dt, policy)?;
            on_frame(k, t, x);
        }
        Ok(())
    }

    /// The frames as an iterator (frame 0, the initial state, first). After an error the
    /// iterator yields it once and then ends.
    pub fn frames<'a, S: System + ?Sized>(
        &'a mut self,
        sys: &'a S,
        t0: f64,
        x0: Vec<f64>,
        frame_dt: f64,
        frames: usize,
        policy: DtPolicy,
    ) -> Frames<'a, S> {
        let error = check_frames(frame_dt, frames)
            .and_then(|()| policy.validate())
            .err();
        Frames {
            stepper: self,
            sys,
            t0,
            t: t0,
            x: x0,
            frame_dt,
            frames,
            next: 0,
            policy,
            error,
            finished: false,
        }
    }
}

/// An iterator over [`Frame`]s; see [`Stepper::frames`].
pub struct Frames<'a, S: System + ?Sized> {
    stepper: &'a mut Stepper,
    sys: &'a S,
    t0: f64,
    t: f64,
    x: Vec<f64>,
    frame_dt: f64,
    frames: usize,
    next: usize,
    policy: DtPolicy,
    error: Option<StepError>,
    finished: bool,
}

impl<S: System + ?Sized> Frames<'_, S> {
    /// The state after the last frame yielded (the last good state after an error).
    pub fn state(&self) -> (f64, &[f64]) {
        (self.t, &self.x)
    }
}

impl<S: System + ?Sized> Iterator for Frames<'_, S> {
    type Item = Result<Frame, StepError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.finished {
            return None;
        }
        if let Some(e) = self.error.take() {
            self.finished = true;
            return Some(Err(e));
        }
        if self.next > self.frames {
            self.finished = true;
            return None;
        }
        let k = self.next;
        if k > 0 {
            let t_frame = self.t0 + k as f64 * self.frame_dt;
            if let Err(e) = self.stepper.advance_to(
                self.sys,
                &mut self.t,
                &mut self.x,
                t_frame,
                self.frame_dt,
                self.policy,
            ) {
                self.finished = true;
                return Some(Err(e));
            }
        }
        self.next += 1;
        Some(Ok(Frame {
            index: k,
            t: self.t,
            x: self.x.clone(),
        }))
    }
}
