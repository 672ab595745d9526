//! The energy study: total energy of a spring and of a Kepler orbit over many periods, for
//! Forward Euler, RK4 and the splitting methods at the same Δt, stepped through the one
//! controller. The data of `energy.svg` and of `stability-plot energy`.
//!
//! Each run lands on frames of `k` steps of Δt (so every step is exactly Δt, up to the
//! rounding of t), chosen so that a frame lasts at least one period; per frame it records the
//! largest relative energy error `|E − E₀|/|E₀|` over the frame's steps (a
//! [`StepHook`](crate::integrate::StepHook) after every step) and, for the orbit, the largest
//! relative angular-momentum error. A run whose energy error passes [`BLOW_UP`] stops there.

use crate::error::StudyError;
use crate::integrate::{
    DtPolicy, Partition, StepHook, StepParams, Stepper, System, method_by_spec,
};
use serde::Serialize;
use std::f64::consts::PI;

/// `x'' = −ω²x − γx'` as the state `[x, v]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oscillator {
    /// Angular frequency ω.
    pub omega: f64,
    /// Damping γ (0: a spring that conserves `E = (v² + ω²x²)/2`).
    pub gamma: f64,
}

impl Oscillator {
    /// Total energy `(v² + ω²x²)/2`.
    pub fn energy(&self, s: &[f64]) -> f64 {
        0.5 * (s[1] * s[1] + self.omega * self.omega * s[0] * s[0])
    }
}

impl System for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn velocity(&self, _t: f64, s: &[f64], out: &mut [f64]) {
        out[0] = s[1];
        out[1] = -self.omega * self.omega * s[0] - self.gamma * s[1];
    }
    fn jacobian(&self, _t: f64, _x: &[f64], jac: &mut nalgebra::DMatrix<f64>) -> bool {
        jac[(0, 1)] = 1.0;
        jac[(1, 0)] = -self.omega * self.omega;
        jac[(1, 1)] = -self.gamma;
        true
    }
    fn partition(&self) -> Option<Partition> {
        Some(Partition {
            acceleration_reads_velocity: self.gamma != 0.0,
            ..Partition::mechanical(1)
        })
    }
}

/// The Kepler problem `r'' = −r/|r|³` (GM = 1) in the plane, state `[x, y, vx, vy]`, started at
/// perihelion of the orbit with semi-major axis 1 and eccentricity `e` (period 2π).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kepler {
    /// Eccentricity in [0, 1).
    pub eccentricity: f64,
}

impl Kepler {
    /// Perihelion `(1 − e, 0)` with speed `√((1 + e)/(1 − e))` along y.
    pub fn initial_state(&self) -> Vec<f64> {
        let e = self.eccentricity;
        vec![1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()]
    }
    /// Total energy `|v|²/2 − 1/|r|` (−1/2 on the orbit).
    pub fn energy(&self, s: &[f64]) -> f64 {
        0.5 * (s[2] * s[2] + s[3] * s[3]) - 1.0 / s[0].hypot(s[1])
    }
    /// Angular momentum `x vy − y vx` (`√(1 − e²)` on the orbit).
    pub fn angular_momentum(&self, s: &[f64]) -> f64 {
        s[0] * s[3] - s[1] * s[2]
    }
}

impl System for Kepler {
    fn dim(&self) -> usize {
        4
    }
    fn velocity(&self, _t: f64, s: &[f64], out: &mut [f64]) {
        let r2 = s[0] * s[0] + s[1] * s[1];
        let k = -1.0 / (r2 * r2.sqrt());
        out[0] = s[2];
        out[1] = s[3];
        out[2] = k * s[0];
        out[3] = k * s[1];
    }
    fn partition(&self) -> Option<Partition> {
        Some(Partition::mechanical(2))
    }
}

/// The methods of the study, in the order of the table and the figure.
pub const ENERGY_METHODS: [&str; 5] = [
    "forward-euler",
    "rk4",
    "symplectic-euler",
    "verlet",
    "forest-ruth",
];

/// Relative energy error at which a run is stopped as blown up.
pub const BLOW_UP: f64 = 1e3;

/// The two problems of the study.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnergyProblem {
    /// The spring `x'' = −x` (ω = 1), from `(1, 0)`.
    Spring,
    /// The Kepler orbit of eccentricity 0.5.
    Kepler,
}

impl EnergyProblem {
    /// The name printed.
    pub fn name(self) -> &'static str {
        match self {
            EnergyProblem::Spring => "spring",
            EnergyProblem::Kepler => "kepler",
        }
    }
    /// The study's Δt: ωΔt = 0.1 on the spring, Δt = 0.03 on the orbit (about 210 steps per
    /// period; ≈ 0.1 of the fastest angular rate, at perihelion).
    pub fn dt(self) -> f64 {
        match self {
            EnergyProblem::Spring => 0.1,
            EnergyProblem::Kepler => 0.03,
        }
    }
    /// The period (2π for both).
    pub fn period(self) -> f64 {
        2.0 * PI
    }
    /// Steps per frame: the fewest that last at least one period.
    pub fn steps_per_frame(self) -> u64 {
        (self.period() / self.dt()).ceil() as u64
    }
}

/// One method on one problem.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnergyRun {
    /// The problem.
    pub problem: EnergyProblem,
    /// The method id.
    pub method: String,
    /// The time step.
    pub dt: f64,
    /// Steps per frame (a frame lasts at least one period).
    pub steps_per_frame: u64,
    /// The frame length `steps_per_frame · Δt`.
    pub frame: f64,
    /// Frames asked for.
    pub frames: usize,
    /// Accepted steps taken.
    pub steps: u64,
    /// v-evaluations made.
    pub v_evaluations: u64,
    /// Per frame: the largest relative energy error over its steps.
    pub energy_error: Vec<f64>,
    /// Per frame (orbit only): the largest relative angular-momentum error.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub angular_momentum_error: Vec<f64>,
    /// The frame (1-based) at which the energy error passed [`BLOW_UP`] and the run stopped.
    pub blew_up_in_frame: Option<usize>,
}

impl EnergyRun {
    /// The first frame's (first period's) largest energy error.
    pub fn first_frame_error(&self) -> f64 {
        self.energy_error.first().copied().unwrap_or(f64::NAN)
    }
    /// The largest energy error over the run.
    pub fn max_error(&self) -> f64 {
        self.energy_error.iter().copied().fold(0.0, f64::max)
    }
    /// True when each frame's largest energy error exceeds the frame before's.
    pub fn drifts_monotonically(&self) -> bool {
        self.energy_error.windows(2).all(|w| w[1] > w[0])
    }
    /// How the energy error behaves: blown up, drifting monotonically, bounded (no period's
    /// largest error above 1.5 × the first period's), or growing otherwise.
    pub fn behaviour(&self) -> &'static str {
        if self.blew_up_in_frame.is_some() {
            "blew up"
        } else if self.drifts_monotonically() {
            "monotone"
        } else if self.max_error() <= 1.5 * self.first_frame_error() {
            "bounded"
        } else {
            "grows"
        }
    }
    /// The largest angular-momentum error over the run (orbit; 0 for the spring).
    pub fn max_angular_momentum_error(&self) -> f64 {
        self.angular_momentum_error
            .iter()
            .copied()
            .fold(0.0, f64::max)
    }
}

/// The per-step measurements of a run.
struct Meter<F: Fn(&[f64]) -> (f64, f64)> {
    measure: F,
    energy: f64,
    momentum: f64,
}

impl<F: Fn(&[f64]) -> (f64, f64)> StepHook for Meter<F> {
    fn after_step(&mut self, _t: f64, x: &mut [f64]) -> bool {
        let (e, l) = (self.measure)(x);
        self.energy = self.energy.max(e);
        self.momentum = self.momentum.max(l);
        false
    }
}

/// Run `method` on `problem` for at least `periods` periods (whole frames of
/// [`steps_per_frame`](EnergyProblem::steps_per_frame) steps).
pub fn energy_run(
    problem: EnergyProblem,
    method: &str,
    periods: usize,
) -> Result<EnergyRun, StudyError> {
    if periods == 0 || periods > MAX_PERIODS {
        return Err(StudyError::BadParameter {
            name: "periods",
            value: periods as f64,
            expected: "1 to 100000",
        });
    }
    let m = method_by_spec(method).map_err(|e| {
        StudyError::Step(crate::error::StepError::Unsupported {
            scheme: method.to_string(),
            reason: e.to_string(),
        })
    })?;
    let mut stepper = Stepper::with_method(m, StepParams::default())?;
    let (dt, k) = (problem.dt(), problem.steps_per_frame());
    let frame = k as f64 * dt;
    let frames = (periods as f64 * problem.period() / frame).ceil() as usize;
    let spring = Oscillator {
        omega: 1.0,
        gamma: 0.0,
    };
    let orbit = Kepler { eccentricity: 0.5 };
    let (mut x, sys, e0, l0): (Vec<f64>, &dyn System, f64, f64) = match problem {
        EnergyProblem::Spring => (vec![1.0, 0.0], &spring, 0.5, 0.0),
        EnergyProblem::Kepler => {
            let x = orbit.initial_state();
            let (e, l) = (orbit.energy(&x), orbit.angular_momentum(&x));
            (x, &orbit, e, l)
        }
    };
    let mut meter = Meter {
        measure: |s: &[f64]| match problem {
            EnergyProblem::Spring => ((spring.energy(s) - e0).abs() / e0.abs(), 0.0),
            EnergyProblem::Kepler => (
                (orbit.energy(s) - e0).abs() / e0.abs(),
                (orbit.angular_momentum(s) - l0).abs() / l0.abs(),
            ),
        },
        energy: 0.0,
        momentum: 0.0,
    };
    let mut run = EnergyRun {
        problem,
        method: stepper.id().to_string(),
        dt,
        steps_per_frame: k,
        frame,
        frames,
        steps: 0,
        v_evaluations: 0,
        energy_error: Vec::with_capacity(frames),
        angular_momentum_error: Vec::new(),
        blew_up_in_frame: None,
    };
    let mut t = 0.0;
    for f in 1..=frames {
        (meter.energy, meter.momentum) = (0.0, 0.0);
        let t_frame = f as f64 * frame;
        let res = stepper.advance_to_with(
            sys,
            &mut t,
            &mut x,
            t_frame,
            frame,
            DtPolicy::Constant(dt),
            &mut meter,
        );
        let blown = res.is_err() || meter.energy.is_nan() || meter.energy > BLOW_UP;
        if let Err(e) = res
            && !matches!(e, crate::error::StepError::NonFiniteState { .. })
        {
            return Err(e.into());
        }
        // a state that overflowed is recorded as the largest double (JSON has no ∞)
        run.energy_error.push(if meter.energy.is_finite() {
            meter.energy
        } else {
            f64::MAX
        });
        if problem == EnergyProblem::Kepler {
            run.angular_momentum_error.push(meter.momentum);
        }
        if blown {
            run.blew_up_in_frame = Some(f);
            break;
        }
    }
    run.steps = stepper.stats().steps;
    run.v_evaluations = stepper.stats().v_evaluations;
    Ok(run)
}

/// The most periods a run may ask for.
pub const MAX_PERIODS: usize = 100_000;

/// The periods of the study.
pub const STUDY_PERIODS: usize = 10_000;

/// Every method of [`ENERGY_METHODS`] on both problems for `periods` periods (two threads).
pub fn energy_study(periods: usize) -> Result<Vec<EnergyRun>, StudyError> {
    let jobs: Vec<(EnergyProblem, &str)> = [EnergyProblem::Spring, EnergyProblem::Kepler]
        .into_iter()
        .flat_map(|p| ENERGY_METHODS.iter().map(move |m| (p, *m)))
        .collect();
    use rayon::prelude::*;
    jobs.par_iter()
        .map(|&(p, m)| energy_run(p, m, periods))
        .collect()
}

/// Wright's experiment: the oscillator `x'' = −x` from `(1, 0)`, one step at a time through
/// [`Stepper::step`], with `ωΔt` cycling through `omega_dts`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WrightRun {
    /// What the run shows.
    pub label: String,
    /// The method id.
    pub method: String,
    /// The cycle of `ωΔt` values.
    pub omega_dts: Vec<f64>,
    /// `|(ωx, v)|` after each step (index 0: the start).
    pub norms: Vec<f64>,
    /// v-evaluations made.
    pub v_evaluations: u64,
}

/// The two steps of Wright's experiment: each alone is stable for Verlet (ωΔt < 2).
pub const WRIGHT_DTS: [f64; 2] = [0.5, 1.9];

/// Steps of Wright's experiment.
pub const WRIGHT_STEPS: usize = 40;

/// One run of Wright's experiment (see [`WrightRun`]).
pub fn wright_run(
    label: &str,
    method: &str,
    omega_dts: &[f64],
    steps: usize,
) -> Result<WrightRun, StudyError> {
    if omega_dts.is_empty() || steps > 1_000_000 {
        return Err(StudyError::BadParameter {
            name: "steps",
            value: steps as f64,
            expected: "at most 10⁶, with at least one ωΔt",
        });
    }
    let m = method_by_spec(method).map_err(|e| {
        StudyError::Step(crate::error::StepError::Unsupported {
            scheme: method.to_string(),
            reason: e.to_string(),
        })
    })?;
    let mut stepper = Stepper::with_method(m, StepParams::default())?;
    let sys = Oscillator {
        omega: 1.0,
        gamma: 0.0,
    };
    let (mut t, mut x) = (0.0, vec![1.0, 0.0]);
    let mut norms = vec![1.0];
    for n in 0..steps {
        stepper.step(&sys, &mut t, &mut x, omega_dts[n % omega_dts.len()])?;
        norms.push(x[0].hypot(x[1]));
    }
    Ok(WrightRun {
        label: label.to_string(),
        method: stepper.id().to_string(),
        omega_dts: omega_dts.to_vec(),
        norms,
        v_evaluations: stepper.stats().v_evaluations,
    })
}

/// The runs of `wright.svg`: Verlet at each constant ωΔt of [`WRIGHT_DTS`], Verlet alternating
/// them, and RK4 alternating them.
pub fn wright_runs() -> Result<Vec<WrightRun>, StudyError> {
    let [a, b] = WRIGHT_DTS;
    let f = |v: f64| format!("{v}");
    Ok(vec![
        wright_run(
            &format!("Verlet, ωΔt = {}", f(a)),
            "verlet",
            &[a],
            WRIGHT_STEPS,
        )?,
        wright_run(
            &format!("Verlet, ωΔt = {}", f(b)),
            "verlet",
            &[b],
            WRIGHT_STEPS,
        )?,
        wright_run(
            &format!("Verlet, ωΔt = {}, {}, {}, …", f(a), f(b), f(a)),
            "verlet",
            &[a, b],
            WRIGHT_STEPS,
        )?,
        wright_run(
            &format!("RK4 (scalar R), ωΔt = {}, {}, …", f(a), f(b)),
            "rk4",
            &[a, b],
            WRIGHT_STEPS,
        )?,
    ])
}
