//! Work-precision: what accuracy costs. For each scheme, the error of every level of a
//! [`ConvergenceStudy`] ladder against its cost, counted as v-evaluations (deterministic; for
//! implicit schemes they include Newton's evaluations and finite-difference Jacobians) and as
//! measured wall time (the median of repeated runs, with the spread; it also includes Jacobians,
//! LU factorisations and solves). [`rank`] answers the user's question: for a target error,
//! which scheme is cheapest, and by how much.
//!
//! ```
//! use stepwise::study::convergence::Case;
//! use stepwise::study::cost::{CostMeasure, CostStudy, rank};
//! let case = Case::by_spec("decay").unwrap();
//! let schemes = [stepwise::scheme::forward_euler(), stepwise::scheme::rk4()];
//! let wp = CostStudy::default().run(&schemes, &case, false).unwrap();
//! let ranking = rank(&wp, 1e-6, CostMeasure::Evaluations).unwrap();
//! assert_eq!(ranking[0].row.id, "rk4"); // Forward Euler never gets there on this ladder
//! assert_eq!(ranking.len(), 1);
//! ```

use super::convergence::{Case, ConvergenceStudy, run_level};
use crate::error::StudyError;
use crate::integrate::{Stats, Stepper, System};
use crate::scheme::Scheme;
use serde::Serialize;
use std::time::Instant;

/// Wall time of one level: the median over repeats, and the spread.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    /// Median seconds per run.
    pub median: f64,
    /// Fastest sample, seconds per run.
    pub min: f64,
    /// Slowest sample, seconds per run.
    pub max: f64,
    /// Samples taken.
    pub repeats: usize,
    /// Runs per sample (short runs are repeated so a sample lasts long enough to time).
    pub runs_per_sample: u64,
}

impl Timing {
    /// The spread `(max − min) / median`.
    pub fn spread(&self) -> f64 {
        (self.max - self.min) / self.median
    }

    /// The two timings cannot be told apart: their sample ranges `[min, max]` overlap, so
    /// which one is faster may change from run to run.
    ///
    /// ```
    /// # use stepwise::study::cost::Timing;
    /// let t = |min, max| Timing { median: 0.5 * (min + max), min, max, repeats: 5, runs_per_sample: 1 };
    /// assert!(t(1.0, 2.0).overlaps(&t(1.9, 3.0)));
    /// assert!(!t(1.0, 2.0).overlaps(&t(2.1, 3.0)));
    /// ```
    pub fn overlaps(&self, other: &Timing) -> bool {
        self.min <= other.max && other.min <= self.max
    }
}

/// One level of one scheme: accuracy and cost.
#[derive(Debug, Clone, PartialEq)]
pub struct CostRow {
    /// The scheme's id.
    pub id: String,
    /// The scheme's display name.
    pub name: String,
    /// The time step.
    pub dt: f64,
    /// The error (max norm over the frame times).
    pub error: f64,
    /// v-evaluations of the whole run.
    pub v_evaluations: u64,
    /// All counters of the run.
    pub stats: Stats,
    /// Wall time, when measured.
    pub timing: Option<Timing>,
}

/// Every scheme's rows on one case, schemes in the order given, levels coarsest first. Levels
/// whose run failed (unstable, Newton gave up) are left out.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkPrecision {
    /// The case's name.
    pub problem: String,
    /// The rows.
    pub rows: Vec<CostRow>,
}

/// How cost is counted when ranking.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CostMeasure {
    /// v-evaluations (deterministic).
    Evaluations,
    /// Median wall time (needs a timed study).
    Seconds,
}

/// The settings of a work-precision study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostStudy {
    /// The Δt ladder and stepping parameters.
    pub convergence: ConvergenceStudy,
    /// Timed samples per level (the median is reported). Default 5.
    pub repeats: usize,
    /// A sample repeats the run until it lasts at least this long, seconds. Default 0.002.
    pub min_sample_seconds: f64,
}

impl Default for CostStudy {
    fn default() -> Self {
        Self {
            convergence: ConvergenceStudy::default(),
            repeats: 5,
            min_sample_seconds: 0.002,
        }
    }
}

impl CostStudy {
    /// Set the ladder.
    pub fn with_convergence(mut self, c: ConvergenceStudy) -> Self {
        self.convergence = c;
        self
    }

    /// Set the timed samples per level.
    pub fn with_repeats(mut self, repeats: usize) -> Self {
        self.repeats = repeats;
        self
    }

    /// Run every scheme over the ladder on `case`; with `timed`, also measure wall time.
    pub fn run<S: System>(
        &self,
        schemes: &[Scheme],
        case: &Case<S>,
        timed: bool,
    ) -> Result<WorkPrecision, StudyError> {
        let mut rows = Vec::new();
        for scheme in schemes {
            rows.extend(self.run_scheme(scheme, case, timed)?);
        }
        Ok(WorkPrecision {
            problem: case.name().to_string(),
            rows,
        })
    }

    /// One scheme's rows.
    pub fn run_scheme<S: System>(
        &self,
        scheme: &Scheme,
        case: &Case<S>,
        timed: bool,
    ) -> Result<Vec<CostRow>, StudyError> {
        if timed && !(1..=1000).contains(&self.repeats) {
            return Err(StudyError::BadParameter {
                name: "repeats",
                value: self.repeats as f64,
                expected: "1 to 1000",
            });
        }
        let conv = self.convergence.run(scheme, case)?;
        let levels: Vec<usize> = (0..conv.levels.len())
            .filter(|&k| conv.levels[k].failure.is_none() && conv.levels[k].error.is_finite())
            .collect();
        let timings = if timed {
            Some(self.time_levels(scheme, case, &levels)?)
        } else {
            None
        };
        Ok(levels
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                let level = &conv.levels[k];
                CostRow {
                    id: conv.id.clone(),
                    name: conv.name.clone(),
                    dt: level.dt,
                    error: level.error,
                    v_evaluations: level.stats.v_evaluations,
                    stats: level.stats,
                    timing: timings.as_ref().map(|t| t[i]),
                }
            })
            .collect())
    }

    /// Time `levels`: each is calibrated (runs per sample) and warmed up, then the samples are
    /// taken round-robin over the levels, so that a burst of load from other processes spoils
    /// one sample of several levels rather than every sample of one.
    fn time_levels<S: System>(
        &self,
        scheme: &Scheme,
        case: &Case<S>,
        levels: &[usize],
    ) -> Result<Vec<Timing>, StudyError> {
        let mut out = Vec::new();
        let mut once = |k: usize| -> Result<f64, StudyError> {
            let m = self.convergence.steps_per_frame_at(k);
            let start = Instant::now();
            let mut stepper = Stepper::new(scheme, self.convergence.params)?;
            run_level(
                &mut stepper,
                case,
                self.convergence.frames_per_step,
                m,
                &mut out,
            )?;
            std::hint::black_box(&out);
            Ok(start.elapsed().as_secs_f64())
        };
        let mut runs = Vec::with_capacity(levels.len());
        for &k in levels {
            let first = once(k)?; // warm-up, and the calibration of runs per sample
            runs.push(
                ((self.min_sample_seconds / first.max(1e-9)).ceil() as u64).clamp(1, 1 << 20),
            );
        }
        let mut samples = vec![Vec::with_capacity(self.repeats); levels.len()];
        for _ in 0..self.repeats {
            for (i, &k) in levels.iter().enumerate() {
                let mut total = 0.0;
                for _ in 0..runs[i] {
                    total += once(k)?;
                }
                samples[i].push(total / runs[i] as f64);
            }
        }
        Ok(samples
            .into_iter()
            .zip(runs)
            .map(|(mut s, runs)| {
                s.sort_by(f64::total_cmp);
                let n = s.len();
                let median = if n % 2 == 1 {
                    s[n / 2]
                } else {
                    0.5 * (s[n / 2 - 1] + s[n / 2])
                };
                Timing {
                    median,
                    min: s[0],
                    max: s[n - 1],
                    repeats: n,
                    runs_per_sample: runs,
                }
            })
            .collect())
    }
}

/// A scheme's cheapest way to reach the target: its cheapest row with `error ≤ target`.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The row.
    pub row: CostRow,
    /// Its cost in the chosen measure.
    pub cost: f64,
    /// `cost` over the cheapest scheme's cost (1 for the cheapest).
    pub ratio: f64,
}

impl Choice {
    /// Ranked by seconds, this choice cannot be told apart from `other` (their timed samples
    /// overlap, see [`Timing::overlaps`]); `false` when either is untimed (v-evaluations are
    /// exact).
    pub fn within_noise_of(&self, other: &Choice) -> bool {
        match (self.row.timing, other.row.timing) {
            (Some(a), Some(b)) => a.overlaps(&b),
            _ => false,
        }
    }
}

/// For `target` error, each scheme's cheapest row reaching it, cheapest scheme first (ties keep
/// the given order). Schemes that never reach it are left out; none reaching it is
/// [`StudyError::TargetNotReached`]. The resolution is the ladder's factor 2 in Δt.
pub fn rank(wp: &WorkPrecision, target: f64, by: CostMeasure) -> Result<Vec<Choice>, StudyError> {
    if !(target > 0.0 && target.is_finite()) {
        return Err(StudyError::BadParameter {
            name: "target error",
            value: target,
            expected: "positive and finite",
        });
    }
    let cost = |r: &CostRow| -> Option<f64> {
        match by {
            CostMeasure::Evaluations => Some(r.v_evaluations as f64),
            CostMeasure::Seconds => r.timing.map(|t| t.median),
        }
    };
    if by == CostMeasure::Seconds && wp.rows.iter().any(|r| r.timing.is_none()) {
        return Err(StudyError::BadParameter {
            name: "timed study",
            value: 0.0,
            expected: "ranking by seconds needs a timed study",
        });
    }
    let mut best: Vec<Choice> = Vec::new();
    for r in wp.rows.iter().filter(|r| r.error <= target) {
        let c = cost(r).unwrap_or(f64::INFINITY);
        match best.iter_mut().find(|b| b.row.id == r.id) {
            Some(b) if c < b.cost => {
                b.row = r.clone();
                b.cost = c;
            }
            Some(_) => {}
            None => best.push(Choice {
                row: r.clone(),
                cost: c,
                ratio: 1.0,
            }),
        }
    }
    if best.is_empty() {
        let best_error = wp
            .rows
            .iter()
            .map(|r| r.error)
            .fold(f64::INFINITY, f64::min);
        return Err(StudyError::TargetNotReached {
            target,
            best: best_error,
        });
    }
    best.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let cheapest = best[0].cost;
    for b in &mut best {
        b.ratio = b.cost / cheapest;
    }
    Ok(best)
}

// ------------------------------------------------------------- the report of `stability-plot cost`

/// One row as the JSON report prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CostRowReport {
    /// The scheme's id.
    pub id: String,
    /// The time step.
    pub dt: f64,
    /// The error (max norm over the frame times).
    pub error: f64,
    /// v-evaluations of the run.
    pub v_evaluations: u64,
    /// Median wall time (with `--by seconds` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    /// (max − min)/median of the timed samples (with `--by seconds` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spread: Option<f64>,
}

impl From<&CostRow> for CostRowReport {
    fn from(r: &CostRow) -> Self {
        Self {
            id: r.id.clone(),
            dt: r.dt,
            error: r.error,
            v_evaluations: r.v_evaluations,
            seconds: r.timing.map(|t| t.median),
            spread: r.timing.map(|t| t.spread()),
        }
    }
}

/// The JSON report of the `cost` command.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CostReportJson {
    /// `evaluations` or `seconds`.
    pub by: &'static str,
    /// Every row of the work-precision table.
    pub rows: Vec<CostRowReport>,
    /// The cheapest row reaching the target, if any.
    pub cheapest: Option<CostRowReport>,
    /// With `--by seconds`: the cheapest and the runner-up cannot be told apart.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub within_noise: Option<bool>,
}

/// A work-precision table with its ranking for a target error, as the `cost` command reports
/// it (text or JSON).
#[derive(Debug, Clone, Copy)]
pub struct CostReport<'a> {
    /// The table.
    pub wp: &'a WorkPrecision,
    /// Frame times the error is measured at.
    pub frames: usize,
    /// Timed samples per row (with [`CostMeasure::Seconds`]).
    pub repeats: usize,
    /// What "cheapest" is measured by.
    pub by: CostMeasure,
    /// The target error.
    pub target: f64,
    /// The ranking of [`rank`], `None` when no row reaches the target.
    pub ranking: Option<&'a [Choice]>,
    /// The ids of the schemes studied (those missing from the ranking are named).
    pub schemes: &'a [&'a str],
}

/// Seconds in a readable unit.
fn fmt_secs(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.1} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{s:.3} s")
    }
}

impl CostReport<'_> {
    fn timed(&self) -> bool {
        self.by == CostMeasure::Seconds
    }

    /// With wall time: whether the cheapest and the runner-up are within the noise.
    pub fn within_noise(&self) -> Option<bool> {
        let r = self.ranking?;
        let (first, next) = (r.first()?, r.get(1)?);
        self.timed().then(|| next.within_noise_of(first))
    }

    /// The JSON form.
    pub fn json(&self) -> CostReportJson {
        CostReportJson {
            by: if self.timed() {
                "seconds"
            } else {
                "evaluations"
            },
            rows: self.wp.rows.iter().map(CostRowReport::from).collect(),
            cheapest: self.ranking.map(|r| CostRowReport::from(&r[0].row)),
            within_noise: self.within_noise(),
        }
    }

    /// The text form: the table, then the cheapest scheme and the ranking.
    pub fn text(&self) -> String {
        let (wp, timed, noise) = (self.wp, self.timed(), self.within_noise());
        let secs = |r: &CostRow| fmt_secs(r.timing.map_or(f64::NAN, |t| t.median));
        let mut text = if timed {
            format!(
                "work-precision on {} (error: max norm over {} frame times; seconds: median of {} samples, spread = (max − min)/median)\n",
                wp.problem, self.frames, self.repeats
            )
        } else {
            format!(
                "work-precision on {} (error: max norm over {} frame times; cost: v-evaluations, deterministic; --by seconds for wall time)\n",
                wp.problem, self.frames,
            )
        };
        let time_head = if timed {
            format!(" {:>12} {:>7}", "seconds", "spread")
        } else {
            String::new()
        };
        text.push_str(&format!(
            "{:<30} {:>12} {:>11} {:>9} {:>9} {:>8}{time_head}\n",
            "scheme", "Δt", "error", "v-evals", "Newton", "solves"
        ));
        for r in &wp.rows {
            let time = match r.timing {
                Some(t) => format!(" {:>12} {:>6.0}%", fmt_secs(t.median), 100.0 * t.spread()),
                None => String::new(),
            };
            text.push_str(&format!(
                "{:<30} {:>12.6e} {:>11.3e} {:>9} {:>9} {:>8}{time}\n",
                r.id,
                r.dt,
                r.error,
                r.v_evaluations,
                r.stats.newton_iterations,
                r.stats.linear_solves,
            ));
        }
        let Some(ranking) = self.ranking else {
            return text;
        };
        let c = &ranking[0];
        let measure = match self.by {
            CostMeasure::Seconds => "median wall time",
            CostMeasure::Evaluations => "v-evaluations",
        };
        let time = if timed {
            format!(", {}", secs(&c.row))
        } else {
            String::new()
        };
        text.push_str(&format!(
            "\ntarget error {:e}: cheapest by {measure} is {} (Δt = {:.6e}, error {:.3e}, {} v-evaluations{time})\n",
            self.target, c.row.id, c.row.dt, c.row.error, c.row.v_evaluations,
        ));
        if let Some(next) = ranking.get(1) {
            text.push_str(&format!(
                "  {:.2}× cheaper than the runner-up, {}",
                next.ratio, next.row.id
            ));
            if noise == Some(true) {
                let (a, b) = (
                    c.row.timing.expect("timed"),
                    next.row.timing.expect("timed"),
                );
                text.push_str(&format!(
                    " — within the noise: the samples overlap ({}: {} to {}; {}: {} to {}), so the order may change from run to run; --by evaluations is exact",
                    c.row.id,
                    fmt_secs(a.min),
                    fmt_secs(a.max),
                    next.row.id,
                    fmt_secs(b.min),
                    fmt_secs(b.max)
                ));
            } else if noise == Some(false) {
                text.push_str(" (beyond the noise: the timed samples do not overlap)");
            }
            text.push('\n');
        }
        let time_head = if timed {
            format!(" {:>12}", "seconds")
        } else {
            String::new()
        };
        text.push_str(&format!(
            "{:<30} {:>12} {:>11} {:>9}{time_head} {:>7}\n",
            "scheme", "Δt", "error", "v-evals", "× cost"
        ));
        for ch in ranking {
            let time = if timed {
                format!(" {:>12}", secs(&ch.row))
            } else {
                String::new()
            };
            let mark = if std::ptr::eq(ch, c) || !ch.within_noise_of(c) {
                ""
            } else {
                "  ≈ (within the noise of the cheapest)"
            };
            text.push_str(&format!(
                "{:<30} {:>12.6e} {:>11.3e} {:>9}{time} {:>7.2}{mark}\n",
                ch.row.id, ch.row.dt, ch.row.error, ch.row.v_evaluations, ch.ratio
            ));
        }
        let missing: Vec<&str> = self
            .schemes
            .iter()
            .copied()
            .filter(|id| !ranking.iter().any(|c| c.row.id == *id))
            .collect();
        if !missing.is_empty() {
            text.push_str(&format!(
                "not reaching the target on this ladder: {}\n",
                missing.join(", ")
            ));
        }
        text
    }
}
