//! The fused explicit integration of a frame: every substep and every stage of an explicit
//! Runge–Kutta tableau run on a tile of [`TILE`] particles while it sits in L1, read from the
//! attribute columns once and written back once per frame.
//!
//! The generic path ([`integrate_chunks`](super::integrate_chunks)) copies each chunk of
//! particles into an ODE state, steps it through the shared [`Stepper`] with whole-chunk stage
//! buffers, zero-fills the flow and acceleration arrays at every evaluation and copies the
//! chunk back. That costs several times the physics when the physics is cheap (a gravity-only
//! scene). Here:
//!
//! * **The controller still picks every Δt.** The world's stepper takes the frame's substeps
//!   on an empty system (no particles, so nothing but the controller and the method's own
//!   bookkeeping runs) and a [`StepHook`] records the time at the end of each step. Substep `k`
//!   starts at `s_k` and lasts `s_{k+1} − s_k`, exactly the `(t, Δt)` the controller hands the
//!   method (it computes `Δt = end − t` and then sets `t = end`). The counters are that run's:
//!   the same steps and velocity evaluations the generic path reports.
//! * **The stages are the tableau's, in [`ExplicitRk`](crate::integrate::method::ExplicitRk)'s
//!   order.** `Yᵢ = x + Σⱼ (Δt aᵢⱼ) Kⱼ` summed left to right over the nonzero `aᵢⱼ` (Y = x
//!   itself when the row is zero), `Kᵢ = v(Yᵢ, s + cᵢ Δt)`, `x ← x + Σᵢ (Δt bᵢ) Kᵢ`, and the
//!   velocity in normalised time is the generic path's expression for expression (fields summed
//!   from zero, forces added from zero, both scaled by τ). Every particle therefore gets the
//!   same bits as on the generic path (but for the uniform-acceleration map below), on any
//!   number of threads: particles are independent and no operation mixes them (tests:
//!   `fast::tests`).
//! * **Effects are evaluated a tile at a time** through their structure-of-arrays entry points
//!   ([`Field::add_velocity_soa`](super::Field::add_velocity_soa),
//!   [`Force::add_acceleration_soa`](super::Force::add_acceleration_soa)), one dynamic call per
//!   effect per stage per tile, each running its lanes in the instruction set
//!   [`simd::dispatch`](crate::simd::dispatch) picks.
//! * **Constant accelerations call nothing.** When the only effects are forces of
//!   [constant acceleration](super::Force::constant_acceleration) (gravity) on second-order
//!   motion and there are no colliders, every explicit tableau's frame is an affine map of
//!   each coordinate, `x ← (x + α v) + β`, `v ← v + γ`, whose coefficients depend on the
//!   tableau, the substeps and the particle's duration only ([`Affine`]): four flops per
//!   coordinate on the interleaved columns, no stages, no transposition and no call
//!   ([`run_task_uniform`]). This is the one case where the bits are not the generic path's:
//!   the map is the stages' sum in real arithmetic, rounded differently (within a few ulps,
//!   tests: `fast::tests`), and for a tableau of order ≥ 2 it is the exact parabola. With
//!   colliders each substep is stepped through its stages in the generic path's arithmetic.
//! * Collisions are resolved after every substep as in the generic path (from each particle's
//!   position before the substep). A substep whose new state is not finite stops its tile (the
//!   tile is left as it was) and the frame fails with the earliest such substep.
//!
//! The path is taken for explicit Butcher tableaux stepped by `ExplicitRk` that are not
//! first-same-as-last (an FSAL pair reuses slopes across substeps, which the counters would
//! show) with at most [`MAX_STAGES`] stages, under the world's fixed-substeps policy; everything
//! else (Shu–Osher forms, FSAL pairs, implicit schemes) takes the generic path.

// Tile loops index by particle on purpose: that is the shape LLVM vectorises.
#![allow(clippy::needless_range_loop)]

use super::{Columns, Effects, ForceInputSoa, ParticleError, Particles, Substeps, Times};
use crate::integrate::{StepHook, Stepper, System};
use crate::scheme::Scheme;
use rayon::prelude::*;

/// Particles per tile: the state, the stage slopes and the scratch of a tile of RK4 with
/// second-order motion and a temperature take ≈ 12 KB, well inside a 32 KB L1 data cache.
pub(super) const TILE: usize = 32;

/// Particles per parallel task (a multiple of [`TILE`]); the result does not depend on it.
const TASK: usize = 4096;

/// The most stages of a tableau this path steps.
pub(super) const MAX_STAGES: usize = crate::integrate::block::MAX_STAGES;

/// The most state components per particle: position, velocity, temperature.
const WIDTH: usize = 7;

/// True when `stepper` steps an explicit Butcher tableau with [`ExplicitRk`] (the method
/// [`method_for`](crate::integrate::method::method_for) picks for it) that this path reproduces
/// bit for bit: not first-same-as-last, at most [`MAX_STAGES`] stages.
pub(super) fn supports(stepper: &Stepper) -> bool {
    #[cfg(test)]
    if tests::REFERENCE.with(std::cell::Cell::get) {
        return false;
    }
    stepper.scheme().is_some_and(|s| {
        let tab = s.tableau();
        stepper.id() == s.id()
            && !stepper.is_implicit()
            && s.shu_osher().is_none()
            && tab.is_explicit()
            && !tab.is_fsal()
            && tab.stages() <= MAX_STAGES
    })
}

/// A system with no particles: the controller and the method run, nothing is evaluated.
struct NoParticles;

impl System for NoParticles {
    fn dim(&self) -> usize {
        0
    }
    fn velocity(&self, _t: f64, _x: &[f64], _out: &mut [f64]) {}
}

/// Records the time at the end of every accepted step.
struct StepEnds<'a>(&'a mut Vec<f64>);

impl StepHook for StepEnds<'_> {
    fn after_step(&mut self, t: f64, _x: &mut [f64]) -> bool {
        self.0.push(t);
        false
    }
}

/// One frame's steps with the tableau's coefficients multiplied out: per substep `k`, the
/// stage times `s_k + cᵢ Δt_k`, the nonzero `Δt_k aᵢⱼ` stage by stage, and the nonzero
/// `Δt_k bᵢ`.
struct Plan {
    stages: usize,
    /// Per stage: the `j` of its nonzero `aᵢⱼ`, in order (`a_cols[a_start[i]..a_start[i + 1]]`).
    a_cols: Vec<usize>,
    a_start: Vec<usize>,
    /// The `i` of the nonzero `bᵢ`.
    b_cols: Vec<usize>,
    /// Per substep: `stages` stage times.
    times: Vec<f64>,
    /// Per substep: `a_cols.len()` coefficients `Δt aᵢⱼ`.
    a: Vec<f64>,
    /// Per substep: `b_cols.len()` coefficients `Δt bᵢ`.
    b: Vec<f64>,
    substeps: usize,
}

impl Plan {
    /// The coefficients of `scheme` for the steps `(s_k, s_{k+1} − s_k)` between `0` and the
    /// recorded step ends.
    fn new(scheme: &Scheme, ends: &[f64]) -> Self {
        let tab = scheme.tableau();
        let (a, b, c) = (tab.a(), tab.b(), tab.c());
        let s = tab.stages();
        let mut a_cols = Vec::new();
        let mut a_start = vec![0];
        for (i, row) in a.iter().enumerate().take(s) {
            a_cols.extend((0..i).filter(|&j| row[j] != 0.0));
            a_start.push(a_cols.len());
        }
        let b_cols: Vec<usize> = (0..s).filter(|&i| b[i] != 0.0).collect();
        let mut plan = Plan {
            stages: s,
            times: Vec::with_capacity(ends.len() * s),
            a: Vec::with_capacity(ends.len() * a_cols.len()),
            b: Vec::with_capacity(ends.len() * b_cols.len()),
            a_cols,
            a_start,
            b_cols,
            substeps: ends.len(),
        };
        let mut t = 0.0;
        for &end in ends {
            let dt = end - t;
            plan.times.extend(c.iter().map(|&ci| t + ci * dt));
            for i in 0..s {
                for &j in &plan.a_cols[plan.a_start[i]..plan.a_start[i + 1]] {
                    plan.a.push(dt * a[i][j]);
                }
            }
            plan.b.extend(plan.b_cols.iter().map(|&i| dt * b[i]));
            t = end;
        }
        plan
    }
}

/// What a task did: collisions, and the earliest substep whose state was not finite.
#[derive(Debug, Default, Clone, Copy)]
struct TaskRun {
    collisions: u64,
    /// Some substep left a state that is not finite.
    failed: bool,
}

/// Integrate every particle over the frame (see the [module docs](self)); returns the
/// controller's counters for the frame and the collision count.
pub(super) fn integrate(
    stepper: &mut Stepper,
    run: &Substeps<'_>,
    effects: Effects<'_>,
    times: &Times<'_>,
    particles: &mut Particles,
) -> Result<(crate::integrate::Stats, u64), ParticleError> {
    let scheme = stepper.scheme().expect("checked by supports").clone();
    // 1. The controller's steps over s ∈ [0, 1].
    let mut ends = Vec::new();
    let before = *stepper.stats();
    stepper.state_changed();
    let mut s = 0.0;
    let policy = run.policy;
    stepper
        .advance_to_with(
            &NoParticles,
            &mut s,
            &mut [],
            1.0,
            1.0,
            policy,
            &mut StepEnds(&mut ends),
        )
        .map_err(|source| ParticleError::Step {
            frame: run.frame,
            t: run.t0,
            scheme: run.scheme.to_string(),
            source,
        })?;
    let counts = stepper.stats().minus(&before);
    #[cfg(test)]
    tests::FUSED_FRAMES.with(|c| c.set(c.get() + 1));
    let plan = Plan::new(&scheme, &ends);
    let uniform = uniform_acceleration(&effects);
    // 2. Every particle, a task of whole tiles at a time.
    let lay = effects.layout;
    let mut rest = Columns::of(particles, lay);
    let mut tasks = Vec::with_capacity(rest.len.div_ceil(TASK));
    while rest.len > 0 {
        let m = rest.len.min(TASK);
        tasks.push(rest.split_off(m));
    }
    let runs: Vec<TaskRun> = tasks
        .into_par_iter()
        .map(|cols| {
            crate::simd::dispatch(
                #[inline(always)]
                || match uniform {
                    Some(acc) => run_task_uniform(&plan, run, acc, times, cols),
                    None => run_task(&plan, run, &effects, times, cols),
                },
            )
        })
        .collect();
    let mut collisions = 0;
    let mut failed = false;
    for r in runs {
        collisions += r.collisions;
        failed |= r.failed;
    }
    match failed {
        true => Err(ParticleError::NonFinite {
            frame: run.frame,
            t: run.t0,
            scheme: run.scheme.to_string(),
            dt: run.substep(stepper) / run.fps,
        }),
        false => Ok((counts, collisions)),
    }
}

/// `[f64; TILE]` per state component.
type Lanes = [[f64; TILE]; WIDTH];

/// The per-particle times of a tile and the evaluation's scratch. Lanes past the tile's last
/// particle (in a task's last tile) hold copies of it: every loop runs over the whole tile,
/// and only the live lanes are written back.
struct TileTimes {
    /// Each particle's start `t₀ᵢ` and duration `τᵢ` in the frame.
    start: [f64; TILE],
    tau: [f64; TILE],
    /// Each particle's time `t₀ᵢ + s τᵢ` at the stage being evaluated.
    t: [f64; TILE],
    /// Masses, when stored.
    mass: [f64; TILE],
    /// The fields' velocity, when a force needs it.
    flow: [[f64; TILE]; 3],
    /// The flow a force sees when none is needed (never written).
    zeros: [f64; TILE],
}

/// The state of a tile: at the start of the substep (`x`), at the stage (`y`), the slopes.
struct TileState {
    x: Lanes,
    y: Lanes,
    k: Vec<Lanes>,
    /// Positions before the substep (collisions).
    prev: [[f64; TILE]; 3],
}

/// `k = dy/ds` for a tile at normalised time `s`: the generic path's `chunk_velocity`,
/// expression for expression, on structure-of-arrays lanes.
#[inline(always)]
fn velocity_tile(
    e: &Effects<'_>,
    has_mass: bool,
    s: f64,
    y: &Lanes,
    k: &mut Lanes,
    sc: &mut TileTimes,
) {
    sc.t = affine(&sc.start, s, &sc.tau);
    let (t, tau) = (&sc.t, &sc.tau);
    let pos = [&y[0][..], &y[1][..], &y[2][..]];
    let (kp, kr) = k.split_at_mut(3);
    let [k0, k1, k2] = kp else {
        unreachable!("three position components")
    };
    match e.layout.vel {
        None => {
            for kc in [&mut *k0, &mut *k1, &mut *k2] {
                *kc = [0.0; TILE];
            }
            for f in e.fields {
                f.add_velocity_soa(t, pos, [&mut k0[..], &mut k1[..], &mut k2[..]]);
            }
            for kc in [k0, k1, k2] {
                *kc = mul(kc, tau);
            }
        }
        Some(o) => {
            for (c, kc) in [k0, k1, k2].into_iter().enumerate() {
                *kc = mul(tau, &y[o + c]);
            }
            let flow: [&[f64]; 3] =
                if !e.fields.is_empty() && e.forces.iter().any(|f| f.needs_flow()) {
                    let [f0, f1, f2] = &mut sc.flow;
                    for fc in [&mut *f0, &mut *f1, &mut *f2] {
                        *fc = [0.0; TILE];
                    }
                    for f in e.fields {
                        f.add_velocity_soa(t, pos, [&mut f0[..], &mut f1[..], &mut f2[..]]);
                    }
                    [&f0[..], &f1[..], &f2[..]]
                } else {
                    [&sc.zeros[..]; 3]
                };
            let (ka, _) = kr[o - 3..].split_at_mut(3);
            let [a0, a1, a2] = ka else {
                unreachable!("three velocity components")
            };
            for ac in [&mut *a0, &mut *a1, &mut *a2] {
                *ac = [0.0; TILE];
            }
            let input = ForceInputSoa {
                t,
                position: pos,
                velocity: [&y[o][..], &y[o + 1][..], &y[o + 2][..]],
                flow,
                mass: has_mass.then_some(&sc.mass[..]),
            };
            for f in e.forces {
                f.add_acceleration_soa(&input, [&mut a0[..], &mut a1[..], &mut a2[..]]);
            }
            for ac in [a0, a1, a2] {
                *ac = mul(ac, tau);
            }
        }
    }
    if let (Some(cool), Some(o)) = (e.cooling, e.layout.temp) {
        let (tau, temp) = (*tau, y[o]);
        let mut r = [0.0; TILE];
        for i in 0..TILE {
            r[i] = tau[i] * cool.rate_of_change(temp[i]);
        }
        kr[o - 3] = r;
    }
}

// The lane loops below work on copies (values, not borrows): LLVM then knows that no store
// aliases a load and vectorises them (as it does `F64x8`'s operators).

/// `y ← y + a x`, lane by lane.
#[inline(always)]
fn axpy(y: &mut [f64; TILE], a: f64, x: &[f64; TILE]) {
    let (mut r, x) = (*y, *x);
    for l in 0..TILE {
        r[l] += a * x[l];
    }
    *y = r;
}

/// `a · b`, lane by lane.
#[inline(always)]
fn mul(a: &[f64; TILE], b: &[f64; TILE]) -> [f64; TILE] {
    let (a, b) = (*a, *b);
    let mut r = [0.0; TILE];
    for l in 0..TILE {
        r[l] = a[l] * b[l];
    }
    r
}

/// `a + s b`, lane by lane.
#[inline(always)]
fn affine(a: &[f64; TILE], s: f64, b: &[f64; TILE]) -> [f64; TILE] {
    let (a, b) = (*a, *b);
    let mut r = [0.0; TILE];
    for l in 0..TILE {
        r[l] = a[l] + s * b[l];
    }
    r
}

/// Lanes `o..o + 3` of `x` from the interleaved `col` (particles `f..f + n`, the lanes past
/// `n` copies of the last).
#[inline(always)]
fn load3(col: &[f64], f: usize, n: usize, x: &mut Lanes, o: usize) {
    let col = &col[3 * f..3 * (f + n)];
    if n == TILE {
        for (i, p) in col.chunks_exact(3).enumerate() {
            for c in 0..3 {
                x[o + c][i] = p[c];
            }
        }
    } else {
        for i in 0..TILE {
            let p = 3 * i.min(n - 1);
            for c in 0..3 {
                x[o + c][i] = col[p + c];
            }
        }
    }
}

/// The first `n` lanes `o..o + 3` of `x` into the interleaved `col` (particles `f..f + n`).
#[inline(always)]
fn store3(x: &Lanes, o: usize, f: usize, n: usize, col: &mut [f64]) {
    let col = &mut col[3 * f..3 * (f + n)];
    for (i, p) in col.chunks_exact_mut(3).enumerate() {
        for c in 0..3 {
            p[c] = x[o + c][i];
        }
    }
}

/// Lanes of `out` from `col[f..f + n]`, the lanes past `n` copies of the last.
#[inline(always)]
fn load1(col: &[f64], f: usize, n: usize, out: &mut [f64; TILE]) {
    let col = &col[f..f + n];
    out[..n].copy_from_slice(col);
    let last = col[n - 1];
    for v in &mut out[n..] {
        *v = last;
    }
}

/// Step the particles of `cols` over the frame, tile by tile (the body run inside
/// [`crate::simd::dispatch`]).
#[inline(always)]
fn run_task(
    plan: &Plan,
    run: &Substeps<'_>,
    e: &Effects<'_>,
    times: &Times<'_>,
    cols: Columns<'_>,
) -> TaskRun {
    let lay = e.layout;
    let (w, vel, temp) = (lay.block, lay.vel, lay.temp);
    let mut st = Box::new(TileState {
        x: [[0.0; TILE]; WIDTH],
        y: [[0.0; TILE]; WIDTH],
        k: vec![[[0.0; TILE]; WIDTH]; plan.stages],
        prev: [[0.0; TILE]; 3],
    });
    let mut sc = Box::new(TileTimes {
        start: [0.0; TILE],
        tau: [0.0; TILE],
        t: [0.0; TILE],
        mass: [0.0; TILE],
        flow: [[0.0; TILE]; 3],
        zeros: [0.0; TILE],
    });
    let (st, sc) = (&mut *st, &mut *sc);
    let mut out = TaskRun::default();
    let Columns {
        first,
        len,
        position,
        mut velocity,
        mut temperature,
        mut age,
        mass,
    } = cols;
    let (na, nb) = (plan.a_cols.len(), plan.b_cols.len());
    'tiles: for f in (0..len).step_by(TILE) {
        let n = TILE.min(len - f);
        // Times::fill's start and duration, per lane
        for l in 0..TILE {
            let i = first + f + l.min(n - 1);
            let s = if i < times.n_old {
                times.t0
            } else {
                times.born[i - times.n_old]
            };
            sc.start[l] = s;
            sc.tau[l] = times.t1 - s;
        }
        // columns → lanes
        load3(position, f, n, &mut st.x, 0);
        if let (Some(o), Some(v)) = (vel, velocity.as_deref()) {
            load3(v, f, n, &mut st.x, o);
        }
        if let (Some(o), Some(tc)) = (temp, temperature.as_deref()) {
            load1(tc, f, n, &mut st.x[o]);
        }
        if let Some(m) = mass {
            load1(m, f, n, &mut sc.mass);
        }
        for k in 0..plan.substeps {
            if !run.colliders.is_empty() {
                st.prev.copy_from_slice(&st.x[..3]);
            }
            let ts = &plan.times[k * plan.stages..(k + 1) * plan.stages];
            let ak = &plan.a[k * na..(k + 1) * na];
            let bk = &plan.b[k * nb..(k + 1) * nb];
            for i in 0..plan.stages {
                let (lo, hi) = (plan.a_start[i], plan.a_start[i + 1]);
                let (done, rest) = st.k.split_at_mut(i);
                if lo == hi {
                    velocity_tile(e, mass.is_some(), ts[i], &st.x, &mut rest[0], sc);
                } else {
                    for c in 0..w {
                        let y = &mut st.y[c];
                        *y = st.x[c];
                        for (&j, &aij) in plan.a_cols[lo..hi].iter().zip(&ak[lo..hi]) {
                            axpy(y, aij, &done[j][c]);
                        }
                    }
                    velocity_tile(e, mass.is_some(), ts[i], &st.y, &mut rest[0], sc);
                }
            }
            let mut bad = 0u64;
            for c in 0..w {
                let x = &mut st.x[c];
                for (&i, &bi) in plan.b_cols.iter().zip(bk) {
                    axpy(x, bi, &st.k[i][c]);
                }
                for l in 0..n {
                    bad |= u64::from((x[l].to_bits() & EXP) == EXP);
                }
            }
            if bad != 0 {
                out.failed = true;
                continue 'tiles;
            }
            if !run.colliders.is_empty() {
                out.collisions += collide(run, vel, n, st);
            }
        }
        // lanes → columns
        store3(&st.x, 0, f, n, position);
        if let (Some(o), Some(v)) = (vel, velocity.as_deref_mut()) {
            store3(&st.x, o, f, n, v);
        }
        if let (Some(o), Some(tc)) = (temp, temperature.as_deref_mut()) {
            tc[f..f + n].copy_from_slice(&st.x[o][..n]);
        }
        if let Some(age) = age.as_deref_mut() {
            for (a, t) in age[f..f + n].iter_mut().zip(&sc.tau[..n]) {
                *a += t;
            }
        }
    }
    out
}

/// The acceleration every particle feels, summed in the generic path's order
/// (`((0 + g₁) + g₂) + …`), when the frame is second-order motion with nothing else in the
/// state, no fields and no cooling, and every force is a
/// [constant acceleration](super::Force::constant_acceleration): the case
/// [`run_task_uniform`] steps.
fn uniform_acceleration(e: &Effects<'_>) -> Option<[f64; 3]> {
    let lay = e.layout;
    if !e.fields.is_empty()
        || e.cooling.is_some()
        || lay.temp.is_some()
        || lay.vel != Some(3)
        || lay.block != 6
    {
        return None;
    }
    let mut acc = [0.0; 3];
    for f in e.forces {
        let g = f.constant_acceleration()?;
        for c in 0..3 {
            acc[c] += g[c];
        }
    }
    Some(acc)
}

/// Particles per block of [`run_task_uniform`]: their `3 · BLOCK` interleaved coordinates
/// fill whole registers of [`LANES`].
const BLOCK: usize = LANES;

/// Coordinates [`Affine::step_lanes`] steps at once (two AVX2 registers of f64).
const LANES: usize = 8;

/// [`run_task`] for a [uniform acceleration](uniform_acceleration) `acc`, where a frame is an
/// affine map of each coordinate.
///
/// The slopes are `k = (τ v(Yᵢ), τ acc)`: the velocity slope is the same at every stage and
/// nothing depends on the stage positions. Without colliders the whole frame is therefore the
/// map [`Affine`] of the tableau and the particle's duration τ, exactly (in real arithmetic)
/// what the tableau's stages compute, at four flops per coordinate: the interleaved position
/// and velocity columns are stepped as flat arrays, [`BLOCK`] particles at a time (lane `e`
/// with the `acc` of axis `e mod 3`), where every particle of the block lived through the whole
/// frame, and one particle at a time (its own τ) elsewhere. Each particle gets the same bits
/// either way, on any number of threads. With colliders (which act after every substep and
/// couple a particle's axes) every substep is stepped through its stages, one particle at a
/// time, in the generic path's arithmetic. A particle whose frame is not finite is left as it
/// was and fails the frame.
#[inline(always)]
fn run_task_uniform(
    plan: &Plan,
    run: &Substeps<'_>,
    acc: [f64; 3],
    times: &Times<'_>,
    cols: Columns<'_>,
) -> TaskRun {
    let Columns {
        first,
        len,
        position,
        velocity,
        age,
        ..
    } = cols;
    let velocity = velocity.expect("second-order motion stores velocities");
    let tau_of = |p: usize| {
        let i = first + p;
        let start = if i < times.n_old {
            times.t0
        } else {
            times.born[i - times.n_old]
        };
        times.t1 - start
    };
    let mut out = TaskRun::default();
    if run.colliders.is_empty() {
        let whole = Affine::new(plan, acc, times.t1 - times.t0);
        // the leading blocks whose particles all lived through the whole frame
        let blocks = (times.n_old.saturating_sub(first)).min(len) / BLOCK;
        let lanes = whole.lanes();
        let blocks_x = position[..3 * BLOCK * blocks].chunks_exact_mut(LANES);
        let blocks_v = velocity[..3 * BLOCK * blocks].chunks_exact_mut(LANES);
        for (q, (x, v)) in blocks_x.zip(blocks_v).enumerate() {
            #[cfg(test)]
            tests::AFFINE_LANES.with(|c| c.set(c.get() + LANES as u64));
            let (x, v) = (
                x.try_into().expect("LANES coordinates"),
                v.try_into().expect("LANES coordinates"),
            );
            out.failed |= !whole.step_lanes(&lanes[q % 3], x, v);
        }
        for p in BLOCK * blocks..len {
            let tau = tau_of(p);
            let own;
            // the same duration to the bit: the same map (a newborn's is its own)
            let map = if tau.to_bits() == whole.tau.to_bits() {
                &whole
            } else {
                own = Affine::new(plan, acc, tau);
                &own
            };
            out.failed |= !map.step_particle(
                &mut position[3 * p..3 * p + 3],
                &mut velocity[3 * p..3 * p + 3],
            );
        }
    } else {
        for p in 0..len {
            let (x, v) = (
                &mut position[3 * p..3 * p + 3],
                &mut velocity[3 * p..3 * p + 3],
            );
            match uniform_particle(plan, run, acc, tau_of(p), x, v) {
                Some(hits) => out.collisions += hits,
                None => out.failed = true,
            }
        }
    }
    if let Some(age) = age {
        for (p, a) in age[..len].iter_mut().enumerate() {
            *a += tau_of(p);
        }
    }
    out
}

/// A frame of second-order motion under a uniform acceleration `acc`, for a particle of
/// duration `τ` in the frame, as the affine map `x ← (x + α v) + βₐ`, `v ← v + γₐ` per axis
/// `a`.
///
/// Substep `k` of an explicit tableau (`Δt = Δt_k`) has the stage velocities
/// `Yᵢ = v + (Σⱼ Δt aᵢⱼ) τ acc` and sets `x ← x + Σᵢ (Δt bᵢ) τ Yᵢ`, `v ← v + (Σᵢ Δt bᵢ) τ acc`:
/// with `Bₖ = Σᵢ Δt bᵢ` and `Sₖ = Σᵢ (Δt bᵢ)(Σⱼ Δt aᵢⱼ)`,
/// `x ← x + Bₖ τ v + Sₖ τ² acc` and `v ← v + Bₖ τ acc`. Composed over the substeps in order,
/// `α = Σₖ Bₖ τ`, `γ = Σₖ Bₖ τ acc` and `β = Σₖ (Bₖ τ γ_k + Sₖ τ² acc)`, `γ_k` the velocity
/// gain before substep `k`. In real arithmetic this is the tableau's result to the last
/// digit; in floating point it differs from the stage-by-stage sums by rounding only (a few
/// ulps of the coordinates, tests: `fast::tests`). For a tableau of order ≥ 2 (`Σ bᵢ = 1`,
/// `Σ bᵢ cᵢ = 1/2`) it is the exact motion `x + τ v + τ² acc / 2`.
#[derive(Debug, Clone, Copy)]
struct Affine {
    tau: f64,
    alpha: f64,
    beta: [f64; 3],
    gamma: [f64; 3],
}

impl Affine {
    fn new(plan: &Plan, acc: [f64; 3], tau: f64) -> Self {
        let (na, nb) = (plan.a_cols.len(), plan.b_cols.len());
        let (mut alpha, mut beta, mut gamma) = (0.0, [0.0; 3], [0.0; 3]);
        for k in 0..plan.substeps {
            let ak = &plan.a[k * na..(k + 1) * na];
            let bk = &plan.b[k * nb..(k + 1) * nb];
            let big_b: f64 = bk.iter().sum();
            let big_s: f64 = plan
                .b_cols
                .iter()
                .zip(bk)
                .map(|(&st, &bi)| {
                    let row: f64 = ak[plan.a_start[st]..plan.a_start[st + 1]].iter().sum();
                    bi * row
                })
                .sum();
            let (bt, st2) = (big_b * tau, big_s * tau * tau);
            for c in 0..3 {
                beta[c] += bt * gamma[c] + st2 * acc[c];
                gamma[c] += bt * acc[c];
            }
            alpha += bt;
        }
        Affine {
            tau,
            alpha,
            beta,
            gamma,
        }
    }

    /// `β` and `γ` per lane for the three axis phases of interleaved blocks: block `q` of
    /// [`LANES`] coordinates starts at axis `LANES·q mod 3`, so the lanes' axes repeat every
    /// three blocks.
    fn lanes(&self) -> [([f64; LANES], [f64; LANES]); 3] {
        std::array::from_fn(|phase| {
            let axis = |l: usize| (LANES * phase + l) % 3;
            (
                std::array::from_fn(|l| self.beta[axis(l)]),
                std::array::from_fn(|l| self.gamma[axis(l)]),
            )
        })
    }

    /// The frame of `LANES` interleaved coordinates with the per-lane `(β, γ)` of their phase;
    /// false, with the coordinates left as they were, when a result is not finite.
    #[inline(always)]
    fn step_lanes(
        &self,
        (beta, gamma): &([f64; LANES], [f64; LANES]),
        x_out: &mut [f64; LANES],
        v_out: &mut [f64; LANES],
    ) -> bool {
        let x: [f64; LANES] = std::array::from_fn(|l| (x_out[l] + self.alpha * v_out[l]) + beta[l]);
        let v: [f64; LANES] = std::array::from_fn(|l| v_out[l] + gamma[l]);
        // `0·e` is ±0 for a finite e and NaN otherwise, and a sum with a NaN is NaN: the
        // block is finite exactly when the sum is 0 (summed as a tree: short chains)
        let z: [f64; LANES] = std::array::from_fn(|l| (x[l] * 0.0) + (v[l] * 0.0));
        let z: [f64; 4] = std::array::from_fn(|l| z[l] + z[l + 4]);
        if (z[0] + z[2]) + (z[1] + z[3]) != 0.0 {
            return false;
        }
        (*x_out, *v_out) = (x, v);
        true
    }

    /// The frame of one particle's position and velocity (three coordinates each), with the
    /// same operations per coordinate as [`step_lanes`](Self::step_lanes); false, with the
    /// particle left as it was, when a result is not finite.
    #[inline(always)]
    fn step_particle(&self, x_out: &mut [f64], v_out: &mut [f64]) -> bool {
        let x: [f64; 3] =
            std::array::from_fn(|c| (x_out[c] + self.alpha * v_out[c]) + self.beta[c]);
        let v: [f64; 3] = std::array::from_fn(|c| v_out[c] + self.gamma[c]);
        if x.iter().chain(&v).any(|e| (e.to_bits() & EXP) == EXP) {
            return false;
        }
        x_out.copy_from_slice(&x);
        v_out.copy_from_slice(&v);
        true
    }
}

/// Substep `k` of the plan on `N` coordinates `x` with velocities `v` (lane `l`: duration
/// `tau[l]`, velocity slope `kv[l]`): the stage velocities `Yᵢ = v + Σⱼ (Δt aᵢⱼ) kv`, their
/// slopes `τ Yᵢ` into `kx`, then `x += Σ (Δt bᵢ) kxᵢ` and `v += Σ (Δt bᵢ) kv`, each sum in
/// the tableau's order.
#[inline(always)]
fn uniform_substep<const N: usize>(
    plan: &Plan,
    k: usize,
    tau: &[f64; N],
    kv: &[f64; N],
    x: &mut [f64; N],
    v: &mut [f64; N],
    kx: &mut [[f64; N]; MAX_STAGES],
) {
    let (na, nb) = (plan.a_cols.len(), plan.b_cols.len());
    let ak = &plan.a[k * na..(k + 1) * na];
    let bk = &plan.b[k * nb..(k + 1) * nb];
    for (st, kst) in kx.iter_mut().enumerate().take(plan.stages) {
        let mut y = *v;
        for &aij in &ak[plan.a_start[st]..plan.a_start[st + 1]] {
            y = axpy_n(y, aij, kv);
        }
        *kst = std::array::from_fn(|l| tau[l] * y[l]);
    }
    for (&st, &bi) in plan.b_cols.iter().zip(bk) {
        *x = axpy_n(*x, bi, &kx[st]);
        *v = axpy_n(*v, bi, kv);
    }
}

/// `y + a x`, lane by lane.
#[inline(always)]
fn axpy_n<const N: usize>(y: [f64; N], a: f64, x: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|l| y[l] + a * x[l])
}

/// The frame of one particle at `x` with velocity `v` (duration `tau`), colliders resolved
/// after every substep: the collisions, or `None` when a substep is not finite (the particle
/// left as it was).
#[inline(always)]
fn uniform_particle(
    plan: &Plan,
    run: &Substeps<'_>,
    acc: [f64; 3],
    tau: f64,
    x_out: &mut [f64],
    v_out: &mut [f64],
) -> Option<u64> {
    let kv = [acc[0] * tau, acc[1] * tau, acc[2] * tau];
    let (mut x, mut v) = (
        [x_out[0], x_out[1], x_out[2]],
        [v_out[0], v_out[1], v_out[2]],
    );
    let mut kx = [[0.0; 3]; MAX_STAGES];
    let mut hits = 0;
    for k in 0..plan.substeps {
        let prev = x;
        uniform_substep(plan, k, &[tau; 3], &kv, &mut x, &mut v, &mut kx);
        if x.iter().chain(&v).any(|e| (e.to_bits() & EXP) == EXP) {
            return None;
        }
        for c in run.colliders {
            if c.resolve(prev, &mut x, Some(&mut v[..])) {
                hits += 1;
            }
        }
    }
    x_out.copy_from_slice(&x);
    v_out.copy_from_slice(&v);
    Some(hits)
}

/// The collisions of the first `n` particles of a tile after a substep, from their positions
/// before it: each particle against every collider in order, as the generic path does.
fn collide(run: &Substeps<'_>, vel: Option<usize>, n: usize, st: &mut TileState) -> u64 {
    let mut hits = 0;
    for l in 0..n {
        let prev = [st.prev[0][l], st.prev[1][l], st.prev[2][l]];
        let mut pos = [st.x[0][l], st.x[1][l], st.x[2][l]];
        let mut v = vel.map(|o| [st.x[o][l], st.x[o + 1][l], st.x[o + 2][l]]);
        for c in run.colliders {
            if c.resolve(prev, &mut pos, v.as_mut().map(|v| &mut v[..])) {
                hits += 1;
            }
        }
        for c in 0..3 {
            st.x[c][l] = pos[c];
        }
        if let (Some(o), Some(v)) = (vel, v) {
            for c in 0..3 {
                st.x[o + c][l] = v[c];
            }
        }
    }
    hits
}

const EXP: u64 = 0x7ff0_0000_0000_0000;

#[cfg(test)]
mod tests {
    use super::super::{
        Attribute, Collider, Cooling, DtPolicy, Field, Force, ForceInput, Gravity, ParticleWorld,
        Plume, Scene, SceneRng, Spring, Wind, simulate,
    };
    use crate::scheme::{Scheme, by_spec, catalogue};
    use num_complex::Complex64;
    use std::cell::Cell;

    thread_local! {
        /// Set by a test to run the generic path on this thread (the reference).
        pub(super) static REFERENCE: Cell<bool> = const { Cell::new(false) };
        /// Frames integrated by the fused path on this thread.
        pub(super) static FUSED_FRAMES: Cell<u64> = const { Cell::new(0) };
        /// Coordinates stepped by the uniform-acceleration frame map's lanes on this thread.
        pub(super) static AFFINE_LANES: Cell<u64> = const { Cell::new(0) };
    }

    fn scene(name: &str) -> Scene {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(name);
        Scene::load(&path).unwrap()
    }

    /// What a run leaves: the dump (or the error's message), the counters, and how many frames
    /// the fused path integrated.
    type Outcome = (String, super::super::Stats, u64);

    /// `run` on the world `make` builds, on the generic path (`reference`) or the fused one,
    /// on `threads` rayon threads, with this thread's counters reset first.
    fn on_path<R: Send>(
        make: &dyn Fn() -> ParticleWorld,
        reference: bool,
        threads: usize,
        run: impl FnOnce(ParticleWorld) -> R + Send,
    ) -> R {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let w = make();
        pool.install(move || {
            REFERENCE.with(|r| r.set(reference));
            FUSED_FRAMES.with(|c| c.set(0));
            AFFINE_LANES.with(|c| c.set(0));
            let out = run(w);
            REFERENCE.with(|r| r.set(false));
            out
        })
    }

    /// Run `frames` frames of the world `make` builds, on the generic path (`reference`) or
    /// the fused one, on `threads` rayon threads.
    fn outcome(
        make: &dyn Fn() -> ParticleWorld,
        frames: u32,
        reference: bool,
        threads: usize,
    ) -> Outcome {
        on_path(make, reference, threads, |mut w| {
            let dump = match simulate(&mut w, frames, true) {
                Ok(sim) => sim.dump.unwrap(),
                Err(e) => format!("error: {e}"),
            };
            (dump, w.stats, FUSED_FRAMES.with(Cell::get))
        })
    }

    /// The fused path on 1 and 2 threads gives the generic path's dump byte for byte and its
    /// counters; returns the fused frames of the 1-thread run.
    fn assert_same(what: &str, make: &dyn Fn() -> ParticleWorld, frames: u32) -> u64 {
        let (ref_dump, ref_stats, ref_fused) = outcome(make, frames, true, 1);
        assert_eq!(
            ref_fused, 0,
            "{what}: the reference run took the generic path"
        );
        let one = outcome(make, frames, false, 1);
        let two = outcome(make, frames, false, 2);
        assert!(ref_dump.len() > 100, "{what}: {ref_dump}");
        assert!(
            ref_dump == one.0,
            "{what}: fused dump differs from the generic path's"
        );
        assert_eq!(ref_stats, one.1, "{what}: counters");
        assert!(one.0 == two.0, "{what}: 1 and 2 threads differ");
        assert_eq!(one.1, two.1, "{what}: counters on 2 threads");
        one.2
    }

    /// `n` extra particles spread over the scene (more than a parallel task, tiles cut short).
    fn with_particles(mut w: ParticleWorld, n: usize) -> ParticleWorld {
        let mut rng = SceneRng::new(3, 9);
        for _ in 0..n {
            let p = [
                rng.range(-0.6, 0.6),
                rng.range(0.0, 1.5),
                rng.range(-0.6, 0.6),
            ];
            let v = [
                rng.range(-1.0, 1.0),
                rng.range(0.0, 3.0),
                rng.range(-1.0, 1.0),
            ];
            let (temp, mass, life) = (rng.range(1200.0, 1900.0), rng.range(0.5, 2.0), 3.0);
            w.particles.push(|a| match a {
                Attribute::Position => p.to_vec(),
                Attribute::Velocity => v.to_vec(),
                Attribute::Temperature => vec![temp],
                Attribute::Mass => vec![mass],
                Attribute::Lifetime => vec![life],
                _ => vec![0.0; a.width()],
            });
        }
        w
    }

    #[test]
    fn every_shipped_scene_gives_the_generic_paths_bytes_on_one_and_two_threads() {
        for name in [
            "campfire.toml",
            "fountain.toml",
            "rain.toml",
            "smoke.toml",
            "snow.toml",
            "stiff-drag.toml",
        ] {
            let sc = scene(name);
            let frames = sc.scene.frames;
            let fused = assert_same(name, &|| sc.build(None, None).unwrap().0, frames);
            assert_eq!(fused, u64::from(frames), "{name}: every frame fused");
        }
    }

    #[test]
    fn every_explicit_scheme_and_substep_count_matches_on_many_particles() {
        // The campfire (fields, cooling, deaths, births) and the fountain (gravity, colliders,
        // ages) with 5000 extra particles: two parallel tasks and a short last tile.
        let campfire = scene("campfire.toml");
        let fountain = scene("fountain.toml");
        let mut fused_schemes = Vec::new();
        for scheme in catalogue() {
            if !scheme.is_explicit() {
                continue;
            }
            for substeps in [1, 3] {
                for (sc, name) in [(&campfire, "campfire"), (&fountain, "fountain")] {
                    let make = || {
                        let (w, _) = sc.build(None, Some(scheme.clone().into())).unwrap();
                        let mut w = with_particles(w, 5000);
                        w.set_dt_policy(
                            DtPolicy::FrameFraction(1.0 / f64::from(substeps)),
                            10,
                            None,
                        )
                        .unwrap();
                        w
                    };
                    let what = format!("{name} {} × {substeps}", scheme.id());
                    let fused = assert_same(&what, &make, 4);
                    if fused > 0 {
                        assert_eq!(fused, 4, "{what}");
                        fused_schemes.push(scheme.id().to_string());
                    }
                }
            }
        }
        fused_schemes.dedup();
        // the Butcher tableaux that are not first-same-as-last are fused; the Shu–Osher form
        // (tvd-rk3) and the FSAL pairs take the generic path
        for id in [
            "forward-euler",
            "midpoint",
            "heun",
            "rk3",
            "rk4",
            "heun-euler",
        ] {
            assert!(
                fused_schemes.iter().any(|s| s == id),
                "{id}: {fused_schemes:?}"
            );
        }
        for id in [
            "tvd-rk3",
            "bogacki-shampine",
            "dormand-prince",
            "tsitouras5",
        ] {
            assert!(
                !fused_schemes.iter().any(|s| s == id),
                "{id}: {fused_schemes:?}"
            );
        }
    }

    /// A force that implements only the interleaved entry point (the structure-of-arrays one
    /// is the trait's default): a velocity- and time-dependent swirl.
    #[derive(Debug)]
    struct Swirl;

    impl Force for Swirl {
        fn name(&self) -> &'static str {
            "swirl"
        }
        fn add_acceleration(&self, input: &ForceInput<'_>, out: &mut [f64]) {
            for (i, a) in out.chunks_exact_mut(3).enumerate() {
                let (v, t) = (&input.velocity[3 * i..3 * i + 3], input.t[i]);
                a[0] += -v[2] * (1.0 + t);
                a[2] += v[0] * (1.0 + t) - input.position[3 * i];
            }
        }
        fn eigenvalues(&self, _min_mass: f64) -> Vec<Complex64> {
            Vec::new()
        }
    }

    /// A mixed world: gravity, a spring, drag toward a wind plus a plume (the flow), a force
    /// without a structure-of-arrays entry point, masses, cooling, a ground and a sphere.
    fn mixed(scheme: Scheme) -> ParticleWorld {
        let fields: Vec<Box<dyn Field>> = vec![
            Box::new(Wind {
                velocity: [0.5, 0.0, -0.2],
            }),
            Box::new(Plume {
                center: [0.0; 3],
                radius: 0.4,
                rise: 1.0,
            }),
        ];
        let forces: Vec<Box<dyn Force>> = vec![
            Box::new(Gravity {
                g: [0.0, -9.81, 0.0],
            }),
            Box::new(Spring {
                anchor: [0.0, 1.0, 0.0],
                stiffness: 3.0,
                damping: 0.2,
            }),
            Box::new(super::super::Drag { k: 0.7 }),
            Box::new(Swirl),
        ];
        let mut w = ParticleWorld::builder(scheme, 24.0)
            .fields(fields)
            .forces(forces)
            .cooling(Some(Cooling {
                rate: 0.5,
                ambient: 300.0,
            }))
            .colliders([
                Collider::Ground {
                    height: 0.0,
                    restitution: 0.5,
                    friction: 0.1,
                },
                Collider::Sphere {
                    center: [0.2, 0.4, 0.0],
                    radius: 0.25,
                    restitution: 0.8,
                    friction: 0.0,
                },
            ])
            .build()
            .unwrap();
        // a mass column, as emitters with a mass would make
        w.particles = super::super::Particles::new(w.particles.attributes().with(Attribute::Mass));
        w.set_dt_policy(DtPolicy::FrameFraction(1.0 / f64::from(2)), 10, None)
            .unwrap();
        with_particles(w, 3000)
    }

    #[test]
    fn forces_flow_masses_cooling_and_collisions_match_the_generic_path() {
        for id in ["rk4", "heun", "forward-euler"] {
            let scheme = by_spec(id).unwrap();
            let make = || mixed(scheme.clone());
            assert!(make().particles.column(Attribute::Mass).is_some());
            assert_eq!(assert_same(id, &make, 6), 6, "{id}: fused");
            let collisions = outcome(&make, 6, false, 1).1.collisions;
            assert!(
                collisions > 100,
                "{id}: the colliders are hit ({collisions})"
            );
        }
    }

    /// The fountain without its colliders: gravity alone, births every frame (particles of
    /// their own durations), ages, deaths, and `extra` particles more.
    fn gravity_only(scheme: Scheme, substeps: u32, extra: usize) -> ParticleWorld {
        let (mut w, _) = scene("fountain.toml")
            .build(None, Some(scheme.into()))
            .unwrap();
        w.colliders.clear();
        w.set_dt_policy(DtPolicy::FrameFraction(1.0 / f64::from(substeps)), 10, None)
            .unwrap();
        with_particles(w, extra)
    }

    /// The positions and velocities after `frames` frames of `make`'s world on the generic path
    /// (`reference`) or the fused one, on `threads` threads, with the counters and the
    /// coordinates the frame map's lanes stepped (on one thread).
    fn states(
        make: &dyn Fn() -> ParticleWorld,
        frames: u32,
        reference: bool,
        threads: usize,
    ) -> (Vec<f64>, Vec<f64>, super::super::Stats, u64) {
        on_path(make, reference, threads, |mut w| {
            for _ in 0..frames {
                w.step_frame().unwrap();
            }
            let col = |a| w.particles.column(a).unwrap().to_vec();
            (
                col(Attribute::Position),
                col(Attribute::Velocity),
                w.stats,
                AFFINE_LANES.with(Cell::get),
            )
        })
    }

    /// Gravity `g` alone on `n` particles (no births, deaths or colliders), `substeps` per frame.
    fn falling(scheme: Scheme, substeps: u32, n: usize, g: [f64; 3]) -> ParticleWorld {
        let mut w = ParticleWorld::builder(scheme, 24.0)
            .force(Box::new(Gravity { g }))
            .build()
            .unwrap();
        w.set_dt_policy(DtPolicy::FrameFraction(1.0 / f64::from(substeps)), 10, None)
            .unwrap();
        with_particles(w, n)
    }

    /// Every coordinate of `got` within `ulps` units in the last place of the largest term
    /// that makes it (`scale`) from `want`.
    fn assert_close(what: &str, got: &[f64], want: &[f64], scale: &[f64], ulps: f64) {
        assert_eq!(got.len(), want.len(), "{what}");
        for (i, ((g, w), s)) in got.iter().zip(want).zip(scale).enumerate() {
            let tol = ulps * f64::EPSILON * s.abs().max(f64::MIN_POSITIVE);
            assert!(
                (g - w).abs() <= tol,
                "{what}[{i}]: {g} vs {w} (tol {tol:e})"
            );
        }
    }

    #[test]
    fn gravity_alone_is_the_tableaus_affine_map_of_each_coordinate() {
        // Every fused scheme, 1 and 3 substeps, 5001 particles (two tasks, a count that is no
        // multiple of the block): after 5 frames the frame map agrees with the stages summed
        // one by one (the generic path) to rounding, with the same counters, the same bits on
        // 1 and 2 threads, and the map's lanes ran on every whole block of every task.
        let g = [0.3, -9.81, 1e-3];
        for scheme in catalogue() {
            if !scheme.is_explicit() {
                continue;
            }
            for substeps in [1, 3] {
                let make = || falling(scheme.clone(), substeps, 5001, g);
                let what = format!("gravity {} × {substeps}", scheme.id());
                let (rx, rv, rstats, _) = states(&make, 5, true, 1);
                let (x1, v1, stats1, lanes) = states(&make, 5, false, 1);
                let (x2, v2, stats2, _) = states(&make, 5, false, 2);
                assert!(x1 == x2 && v1 == v2, "{what}: 1 and 2 threads differ");
                assert_eq!(rstats, stats1, "{what}: counters");
                assert_eq!(stats1, stats2, "{what}: counters on 2 threads");
                let fused = scheme.shu_osher().is_none() && !scheme.tableau().is_fsal();
                if !fused {
                    assert!(x1 == rx && v1 == rv, "{what}: the generic path on both");
                    assert_eq!(lanes, 0, "{what}");
                    continue;
                }
                // 4096 + 904 particles in whole blocks of 8, 5 frames, 3 coordinates each
                assert_eq!(lanes, 5 * 3 * (4096 + 904), "{what}: lanes");
                // the scale of a coordinate: its size and its velocity's over a few frames
                let vs: Vec<f64> = rv.iter().map(|v| v.abs() + 1.0).collect();
                let xs: Vec<f64> = rx.iter().zip(&vs).map(|(x, v)| x.abs() + v).collect();
                assert_close(&what, &x1, &rx, &xs, 16.0);
                assert_close(&what, &v1, &rv, &vs, 16.0);
            }
        }
        // two gravities sum in the generic path's order
        let make = || {
            let mut w = falling(by_spec("rk4").unwrap(), 2, 700, g);
            w.forces.push(Box::new(Gravity {
                g: [0.3, 1e-17, -0.1],
            }));
            w
        };
        let (rx, rv, _, _) = states(&make, 5, true, 1);
        let (x1, v1, _, lanes) = states(&make, 5, false, 1);
        assert!(lanes > 0);
        assert_close(
            "two gravities",
            &x1,
            &rx,
            &rx.iter().map(|x| x.abs() + 2.0).collect::<Vec<_>>(),
            16.0,
        );
        assert_close(
            "two gravities",
            &v1,
            &rv,
            &rv.iter().map(|v| v.abs() + 1.0).collect::<Vec<_>>(),
            16.0,
        );
    }

    #[test]
    fn gravity_alone_on_a_second_order_tableau_is_the_exact_parabola() {
        // Σbᵢ = 1 and Σbᵢcᵢ = 1/2: any number of substeps gives x + v T + g T²/2, v + g T
        // (T = 1/24 s) exactly in real arithmetic; the frame map is within rounding of it.
        // Forward Euler (first order) over m substeps gives x + v T + g T² (m − 1)/(2m).
        let g = [0.3, -9.81, 1e-3];
        let t = 1.0 / 24.0;
        for (id, substeps) in [
            ("rk4", 1),
            ("rk4", 3),
            ("heun", 2),
            ("rk3", 1),
            ("forward-euler", 4),
        ] {
            let make = || falling(by_spec(id).unwrap(), substeps, 3000, g);
            let w0 = make();
            let x0 = w0.particles.column(Attribute::Position).unwrap().to_vec();
            let v0 = w0.particles.column(Attribute::Velocity).unwrap().to_vec();
            let (x1, v1, _, lanes) = states(&make, 1, false, 1);
            assert!(lanes > 0, "{id}");
            let m = f64::from(substeps);
            let half = if id == "forward-euler" {
                (m - 1.0) / (2.0 * m)
            } else {
                0.5
            };
            let want_x: Vec<f64> = (0..x0.len())
                .map(|i| x0[i] + v0[i] * t + g[i % 3] * t * t * half)
                .collect();
            let want_v: Vec<f64> = (0..v0.len()).map(|i| v0[i] + g[i % 3] * t).collect();
            let xs: Vec<f64> = x0
                .iter()
                .zip(&v0)
                .map(|(x, v)| x.abs() + v.abs() + 1.0)
                .collect();
            let vs: Vec<f64> = v0.iter().map(|v| v.abs() + 1.0).collect();
            assert_close(id, &x1, &want_x, &xs, 8.0);
            assert_close(id, &v1, &want_v, &vs, 8.0);
        }
    }

    #[test]
    fn gravity_that_overflows_fails_the_frame_as_on_the_generic_path() {
        let make = || {
            let mut w = gravity_only(by_spec("rk4").unwrap(), 1, 100);
            w.forces = vec![Box::new(Gravity {
                g: [0.0, -1e308, 0.0],
            })];
            w
        };
        fails_as_on_the_generic_path(&make);
    }

    #[test]
    fn a_state_that_blows_up_fails_the_frame_as_on_the_generic_path() {
        // Forward Euler with drag k/m = 1000 at Δt = 1/24: |1 − Δt k/m| ≈ 41 per step.
        let make = || {
            let mut w = ParticleWorld::builder(by_spec("forward-euler").unwrap(), 24.0)
                .force(Box::new(super::super::Drag { k: 1000.0 }))
                .build()
                .unwrap();
            w.set_dt_policy(DtPolicy::FrameFraction(1.0 / f64::from(1)), 10, None)
                .unwrap();
            with_particles(w, 300)
        };
        fails_as_on_the_generic_path(&make);
    }

    /// 400 frames of `make`'s world fail with a non-finite state on the generic path, and the
    /// fused path fails with the same message and counters.
    fn fails_as_on_the_generic_path(make: &dyn Fn() -> ParticleWorld) {
        let reference = outcome(make, 400, true, 1);
        let fused = outcome(make, 400, false, 1);
        assert!(
            reference.0.starts_with("error: state became non-finite"),
            "{}",
            reference.0
        );
        assert_eq!(reference.0, fused.0);
        assert_eq!(reference.1, fused.1);
    }
}
