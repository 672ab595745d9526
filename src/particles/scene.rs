//! Scene files: TOML (serde) describing which effects a particle world runs.
//!
//! Every table and key is documented on the types below and printed by
//! `particles --list-effects`. Unknown keys and effect kinds are errors
//! (`deny_unknown_fields`), and every value is checked while it is read (finite numbers,
//! non-negative rates, restitution in [0, 1], a known scheme id), so an error always names the
//! file, the line and the key.
//!
//! ```toml
//! [scene]
//! fps = 24
//! frames = 48
//! scheme = "rk4"
//!
//! [[emitter]]
//! rate = 2.5
//! variance = 0.5
//! shape = { kind = "point", center = [0, 0, 0] }
//! velocity = { mean = [0, 5, 0] }
//!
//! [[force]]
//! kind = "gravity"
//! ```

use super::{
    Collider, Cooling, CurlNoise, Death, Defaults, Emitter, Field, Force, Gravity, ParticleError,
    ParticleWorld, Plume, Shape, Vortex, Wind, WorldScheme, emit, force,
};
use crate::integrate::DtPolicy;
use crate::scheme::{Scheme, by_spec};
use serde::{Deserialize, Deserializer, de::Error as _};
use std::path::Path;

/// A scene file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file could not be read.
    #[error("{path}: cannot read scene: {message}")]
    Io {
        /// The path as given.
        path: String,
        /// The OS error.
        message: String,
    },
    /// The file is not a valid scene.
    #[error("{path}:{line}:{column}: key `{key}`: {message}")]
    Invalid {
        /// The path as given.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The key at fault (or the table, when the key is missing).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The world could not be set up (e.g. no stable Δt for the scheme).
    #[error("{path}: {source}")]
    World {
        /// The path as given.
        path: String,
        /// The cause.
        source: Box<ParticleError>,
    },
}

// ---------- checked scalar types: every value is validated where it is read ----------

/// A number as written in a scene: an integer, a float, or a fraction string such as `"1/24"`.
fn number<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = f64;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a number or a fraction string such as \"1/24\"")
        }
        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<f64, E> {
            Ok(v)
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<f64, E> {
            Ok(v as f64)
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<f64, E> {
            Ok(v as f64)
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<f64, E> {
            crate::numbers::parse_fraction(v).map_err(E::custom)
        }
    }
    d.deserialize_any(V)
}

/// A value that must be written as a table (`{ mean = 1 }` or a `[header]`), never as an array:
/// serde would otherwise read `lifetime = [1, 2]` positionally as `{ mean = 1, spread = 2 }`.
fn table<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<T, D::Error> {
    struct V<T>(std::marker::PhantomData<T>);
    impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for V<T> {
        type Value = T;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a table ({ key = value, … } or a [header])")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            T::deserialize(serde::de::value::MapAccessDeserializer::new(map))
        }
    }
    d.deserialize_map(V(std::marker::PhantomData))
}

/// [`table`] for an optional key.
fn opt_table<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    table(d).map(Some)
}

/// An array of exactly `N` entries (serde alone ignores extra entries of a fixed-size array).
fn exactly<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> Result<[T; N], D::Error> {
    let v = Vec::<T>::deserialize(d)?;
    let n = v.len();
    v.try_into()
        .map_err(|_| D::Error::custom(format!("must have exactly {N} components, got {n}")))
}

/// The longest scene `name` (it becomes a file name stem).
pub const MAX_NAME_LEN: usize = 64;

/// Check that `name` is a plain file stem: 1..=[`MAX_NAME_LEN`] characters, no path separator,
/// no `..`, not starting with `.`, no control characters. Output paths come only from `--out`.
pub fn check_stem(name: &str) -> Result<(), String> {
    let n = name.chars().count();
    if n == 0 || n > MAX_NAME_LEN {
        return Err(format!(
            "name must have 1 to {MAX_NAME_LEN} characters, got {n}"
        ));
    }
    if name.contains(['/', '\\']) || name.contains("..") || name.starts_with('.') {
        return Err(format!(
            "name must be a plain file stem (no `/`, `\\`, `..` or leading `.`), got {:?}",
            name
        ));
    }
    if name.chars().any(char::is_control) || name.contains(':') {
        return Err(format!(
            "name must not contain control characters or `:`, got {name:?}"
        ));
    }
    Ok(())
}

/// A scene `name`: a plain file stem ([`check_stem`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stem(pub String);
impl<'de> Deserialize<'de> for Stem {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        check_stem(&s).map_err(D::Error::custom)?;
        Ok(Stem(s))
    }
}

/// The largest image side in pixels.
pub const MAX_PIXELS: u32 = 8192;

/// An image side in pixels, 1..=[`MAX_PIXELS`].
fn pixels<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = i64::deserialize(d)?;
    if (1..=i64::from(MAX_PIXELS)).contains(&v) {
        Ok(v as u32)
    } else {
        Err(D::Error::custom(format!(
            "must lie in 1..={MAX_PIXELS} pixels, got {v}"
        )))
    }
}

/// A substep count, 1..=[`super::MAX_SUBSTEPS`].
fn substep_count<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = i64::deserialize(d)?;
    if (1..=i64::from(super::MAX_SUBSTEPS)).contains(&v) {
        Ok(v as u32)
    } else {
        Err(D::Error::custom(format!(
            "must lie in 1..={}, got {v}",
            super::MAX_SUBSTEPS
        )))
    }
}

/// A finite number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finite(pub f64);
impl<'de> Deserialize<'de> for Finite {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = number(d)?;
        if v.is_finite() {
            Ok(Finite(v))
        } else {
            Err(D::Error::custom(format!(
                "must be a finite number, got {v}"
            )))
        }
    }
}

/// A finite number ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonNeg(pub f64);
impl<'de> Deserialize<'de> for NonNeg {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = number(d)?;
        if v.is_finite() && v >= 0.0 {
            Ok(NonNeg(v))
        } else {
            Err(D::Error::custom(format!(
                "must be a finite number ≥ 0, got {v}"
            )))
        }
    }
}

/// A particle count per period: finite, in [0, 10⁷] (more per period would exhaust memory).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rate(pub f64);
impl<'de> Deserialize<'de> for Rate {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = number(d)?;
        if (0.0..=1e7).contains(&v) {
            Ok(Rate(v))
        } else {
            Err(D::Error::custom(format!("must lie in [0, 1e7], got {v}")))
        }
    }
}

/// A finite number > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Positive(pub f64);
impl<'de> Deserialize<'de> for Positive {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = number(d)?;
        if v.is_finite() && v > 0.0 {
            Ok(Positive(v))
        } else {
            Err(D::Error::custom(format!(
                "must be a finite number > 0, got {v}"
            )))
        }
    }
}

/// A number in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit(pub f64);
impl<'de> Deserialize<'de> for Unit {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = number(d)?;
        if (0.0..=1.0).contains(&v) {
            Ok(Unit(v))
        } else {
            Err(D::Error::custom(format!("must lie in [0, 1], got {v}")))
        }
    }
}

/// A vector of three finite numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vec3(pub [f64; 3]);
impl<'de> Deserialize<'de> for Vec3 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        struct N(#[serde(deserialize_with = "number")] f64);
        let v: [N; 3] = exactly(d)?;
        let v = v.map(|n| n.0);
        if v.iter().all(|c| c.is_finite()) {
            Ok(Vec3(v))
        } else {
            Err(D::Error::custom(format!(
                "components must be finite, got {v:?}"
            )))
        }
    }
}

/// A non-zero direction, normalised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction(pub [f64; 3]);
impl<'de> Deserialize<'de> for Direction {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let Vec3(v) = Vec3::deserialize(d)?;
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if l > 0.0 {
            Ok(Direction(v.map(|c| c / l)))
        } else {
            Err(D::Error::custom("must be a non-zero vector"))
        }
    }
}

/// A scheme: a catalogue spec such as `"rk4"` or `"modified-euler:alpha=0.6"`.
#[derive(Debug, Clone)]
pub struct SchemeSpec(pub Scheme);
impl<'de> Deserialize<'de> for SchemeSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        by_spec(&s).map(SchemeSpec).map_err(D::Error::custom)
    }
}

/// The scene's method: a splitting id (`"verlet"`, `"forest-ruth"`, …, scenes with forces only)
/// or any catalogue spec such as `"rk4"` or `"modified-euler:alpha=0.6"`.
#[derive(Debug, Clone)]
pub struct MethodSpec(pub WorldScheme);
impl<'de> Deserialize<'de> for MethodSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map(MethodSpec).map_err(D::Error::custom)
    }
}

/// The Δt policy: `"frame"` (Δt = frame time / substeps), `"stable"`, `"auto"`, `"adaptive"`
/// (error-based, with `rtol` and `atol`), or a number (a constant Δt in seconds, landing on the
/// frames by the lecture's rule).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DtSpec {
    /// `"frame"`.
    Frame,
    /// `"stable"`.
    Stable,
    /// `"auto"`.
    Auto,
    /// `"adaptive"`.
    Adaptive,
    /// A constant Δt (s).
    Max(f64),
}
impl<'de> Deserialize<'de> for DtSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            S(String),
            N(f64),
        }
        match Raw::deserialize(d).map_err(|_| {
            D::Error::custom(
                "expected \"frame\", \"stable\", \"auto\", \"adaptive\" or a Δt in seconds",
            )
        })? {
            Raw::S(s) => match s.as_str() {
                "frame" => Ok(DtSpec::Frame),
                "stable" => Ok(DtSpec::Stable),
                "auto" => Ok(DtSpec::Auto),
                "adaptive" => Ok(DtSpec::Adaptive),
                _ => match crate::numbers::parse_fraction(&s) {
                    Ok(v) if v.is_finite() && v > 0.0 => Ok(DtSpec::Max(v)),
                    _ => Err(D::Error::custom(format!(
                        "unknown dt policy `{s}`; expected \"frame\", \"stable\", \"auto\", \"adaptive\" or a Δt in seconds"
                    ))),
                },
            },
            Raw::N(v) if v.is_finite() && v > 0.0 => Ok(DtSpec::Max(v)),
            Raw::N(v) => Err(D::Error::custom(format!("dt must be > 0, got {v}"))),
        }
    }
}

// ---------- limits of a run ----------

/// The most frames a run may have.
pub const MAX_FRAMES: u32 = 100_000;
/// The most emission periods the emitters of a run may fill, all together.
pub const MAX_PERIODS: f64 = 1e7;
/// The most particles that may be alive at once (bounded from the emitters).
pub const MAX_LIVE: u64 = 1_000_000;
/// Bytes of one particle in a kept frame, at most (id and every attribute column).
pub const BYTES_PER_PARTICLE: u64 = 8 * 12;
/// The most bytes of particle snapshots (all frames) a run keeps for rendering.
pub const MAX_SNAPSHOT_BYTES: u64 = 512 << 20;

/// The most particles drawn over a run's frames (Σ over frames of the live count, bounded from
/// above): drawing costs about 10–100 µs a particle.
pub const MAX_DRAWN: u64 = 500_000;
/// The most rows of a `--dump` (one per live particle per frame, about 300 bytes each).
pub const MAX_DUMP_ROWS: u64 = 1_000_000;

impl Budget {
    /// Check the outputs asked for: drawing frames (`draw`) and the CSV dump (`dump`).
    pub fn check_outputs(&self, draw: bool, dump: bool) -> Result<(), String> {
        if draw && self.particle_frames > MAX_DRAWN {
            return Err(format!(
                "drawing up to {} particles over the frames is more than the limit of {MAX_DRAWN}: fewer frames or particles",
                self.particle_frames
            ));
        }
        if dump && self.particle_frames > MAX_DUMP_ROWS {
            return Err(format!(
                "the dump could have up to {} rows, more than the limit of {MAX_DUMP_ROWS}: fewer frames or particles",
                self.particle_frames
            ));
        }
        Ok(())
    }
}

/// Upper bounds of a run's size, from [`Scene::budget`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Particles alive at once, at most.
    pub peak_live: u64,
    /// Σ over frames of the live particles, at most (rows of the dump, particles drawn).
    pub particle_frames: u64,
}

// ---------- the file's tables ----------

/// A whole scene file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// `[scene]`: timing, scheme and Δt policy (every key has a default).
    #[serde(default, deserialize_with = "table")]
    pub scene: SceneTable,
    /// `[render]`: the picture.
    #[serde(default, deserialize_with = "table")]
    pub render: RenderTable,
    /// `[[emitter]]`: where and how particles are born.
    #[serde(default)]
    pub emitter: Vec<EmitterTable>,
    /// `[[field]]`: velocity fields.
    #[serde(default)]
    pub field: Vec<FieldTable>,
    /// `[[force]]`: forces (their presence makes motion second order).
    #[serde(default)]
    pub force: Vec<ForceTable>,
    /// `[cooling]`: temperature relaxation.
    #[serde(default, deserialize_with = "opt_table")]
    pub cooling: Option<CoolingTable>,
    /// `[[death]]`: death rules.
    #[serde(default)]
    pub death: Vec<DeathTable>,
    /// `[[collider]]`: static colliders.
    #[serde(default)]
    pub collider: Vec<ColliderTable>,
}

fn default_fps() -> Positive {
    Positive(24.0)
}
fn default_frames() -> u32 {
    48
}
fn default_scheme() -> MethodSpec {
    MethodSpec(crate::scheme::rk4().into())
}
fn default_dt() -> DtSpec {
    DtSpec::Frame
}
fn default_substeps() -> u32 {
    1
}
fn default_fudge() -> Unit {
    Unit(0.9)
}
fn default_max_substeps() -> u32 {
    16
}
fn default_fallback() -> SchemeSpec {
    SchemeSpec(crate::scheme::backward_euler())
}

/// `[scene]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneTable {
    /// A name for the output files: a plain file stem of at most [`MAX_NAME_LEN`] characters
    /// (default: the scene file's stem).
    pub name: Option<Stem>,
    /// Frames per second (default 24).
    #[serde(default = "default_fps")]
    pub fps: Positive,
    /// Frames to compute (default 48).
    #[serde(default = "default_frames")]
    pub frames: u32,
    /// Random seed (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Scheme id (default `"rk4"`), any catalogue spec, or a splitting method (`"verlet"`,
    /// `"symplectic-euler"`, `"forest-ruth"`, …) for scenes with forces.
    #[serde(default = "default_scheme")]
    pub scheme: MethodSpec,
    /// A TOML tableau file (path relative to the scene file) used instead of `scheme`.
    pub tableau: Option<String>,
    /// Δt policy (default `"frame"`).
    #[serde(default = "default_dt")]
    pub dt: DtSpec,
    /// Substeps per frame with `dt = "frame"` (default 1), 1..=[`super::MAX_SUBSTEPS`].
    #[serde(default = "default_substeps", deserialize_with = "substep_count")]
    pub substeps: u32,
    /// Fudge factor for `"stable"`/`"auto"` (default 0.9).
    #[serde(default = "default_fudge")]
    pub fudge: Unit,
    /// Most substeps per frame before `"auto"` switches to `fallback` (default 16),
    /// 1..=[`super::MAX_SUBSTEPS`].
    #[serde(default = "default_max_substeps", deserialize_with = "substep_count")]
    pub max_substeps: u32,
    /// The implicit scheme `"auto"` switches to (default `"backward-euler"`).
    #[serde(default = "default_fallback")]
    pub fallback: SchemeSpec,
    /// Relative tolerance of `dt = "adaptive"`, in [0, 1) (default 10⁻³).
    pub rtol: Option<Rtol>,
    /// Absolute tolerance of `dt = "adaptive"` (m, m/s, K: the state's units), > 0 (default
    /// 10⁻⁶).
    pub atol: Option<Positive>,
}

/// The default `rtol` of `dt = "adaptive"` (SciPy's and MATLAB's).
pub const DEFAULT_RTOL: f64 = 1e-3;
/// The default `atol` of `dt = "adaptive"`.
pub const DEFAULT_ATOL: f64 = 1e-6;

/// A relative tolerance in [0, 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rtol(pub f64);
impl<'de> Deserialize<'de> for Rtol {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = number(d)?;
        if (0.0..1.0).contains(&v) {
            Ok(Rtol(v))
        } else {
            Err(D::Error::custom(format!("must lie in [0, 1), got {v}")))
        }
    }
}

impl Default for SceneTable {
    fn default() -> Self {
        SceneTable {
            name: None,
            fps: default_fps(),
            frames: default_frames(),
            seed: 0,
            scheme: default_scheme(),
            tableau: None,
            dt: default_dt(),
            substeps: default_substeps(),
            fudge: default_fudge(),
            max_substeps: default_max_substeps(),
            fallback: default_fallback(),
            rtol: None,
            atol: None,
        }
    }
}

// ---------- [render]: the picture (keys read by `particles::render`) ----------

fn default_size() -> u32 {
    480
}
fn default_view() -> [Finite; 4] {
    [Finite(-1.0), Finite(1.0), Finite(-0.2), Finite(1.8)]
}
fn default_color() -> [Unit; 3] {
    [Unit(1.0), Unit(1.0), Unit(1.0)]
}
fn default_background() -> [Unit; 3] {
    [Unit(0.0), Unit(0.0), Unit(0.0)]
}
fn default_collider_color() -> [Unit; 3] {
    [Unit(0.42), Unit(0.45), Unit(0.52)]
}
fn default_radius() -> Positive {
    Positive(0.01)
}
fn default_exposure() -> Positive {
    Positive(1.0)
}
fn default_white() -> Positive {
    Positive(2000.0)
}
fn default_over_life() -> OverLife {
    OverLife(vec![1.0])
}
fn default_shutter() -> Unit {
    Unit(0.5)
}
fn default_luminance_exponent() -> UnitPositive {
    UnitPositive(1.0)
}
/// A number in (0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitPositive(pub f64);
impl<'de> Deserialize<'de> for UnitPositive {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = f64::deserialize(d)?;
        if v > 0.0 && v <= 1.0 {
            Ok(UnitPositive(v))
        } else {
            Err(D::Error::custom(format!("must lie in (0, 1], got {v}")))
        }
    }
}
fn default_glow_radius() -> Positive {
    Positive(4.0)
}

/// Keys over life: 1 to 64 numbers ≥ 0 at evenly spaced fractions of life (`age / lifetime`),
/// interpolated linearly.
#[derive(Debug, Clone, PartialEq)]
pub struct OverLife(pub Vec<f64>);
impl<'de> Deserialize<'de> for OverLife {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<NonNeg>::deserialize(d)?;
        if v.is_empty() || v.len() > 64 {
            return Err(D::Error::custom(format!(
                "must list 1 to 64 values, got {}",
                v.len()
            )));
        }
        Ok(OverLife(v.into_iter().map(|x| x.0).collect()))
    }
}

/// Colour keys over life: 1 to 64 sRGB colours, components in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct ColorsOverLife(pub Vec<[f64; 3]>);
impl<'de> Deserialize<'de> for ColorsOverLife {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<Vec<Unit>>::deserialize(d)?;
        if v.is_empty() || v.len() > 64 {
            return Err(D::Error::custom(format!(
                "must list 1 to 64 colours, got {}",
                v.len()
            )));
        }
        v.into_iter()
            .map(|c| match c[..] {
                [r, g, b] => Ok([r.0, g.0, b.0]),
                _ => Err(D::Error::custom(format!(
                    "each colour must have exactly 3 components, got {}",
                    c.len()
                ))),
            })
            .collect::<Result<_, _>>()
            .map(ColorsOverLife)
    }
}

/// `[render]`: an orthographic view of the x–y plane (y up).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderTable {
    /// Image width in pixels (default 480), 1..=[`MAX_PIXELS`].
    #[serde(default = "default_size", deserialize_with = "pixels")]
    pub width: u32,
    /// Image height in pixels (default 480), 1..=[`MAX_PIXELS`].
    #[serde(default = "default_size", deserialize_with = "pixels")]
    pub height: u32,
    /// `[x_min, x_max, y_min, y_max]` in metres (default `[-1, 1, -0.2, 1.8]`).
    #[serde(default = "default_view", deserialize_with = "exactly")]
    pub view: [Finite; 4],
    /// sRGB colour of particles without temperature, three components in [0, 1] (default white).
    #[serde(default = "default_color", deserialize_with = "exactly")]
    pub color: [Unit; 3],
    /// sRGB background colour (default black).
    #[serde(default = "default_background", deserialize_with = "exactly")]
    pub background: [Unit; 3],
    /// Sprite radius (m) of particles without a radius attribute (default 0.01).
    #[serde(default = "default_radius")]
    pub radius: Positive,
    /// Exposure multiplying all particle light before tone mapping (default 1).
    #[serde(default = "default_exposure")]
    pub exposure: Positive,
    /// Temperature (K) whose blackbody luminance maps to `exposure` (default 2000).
    #[serde(default = "default_white")]
    pub white_temperature: Positive,
    /// Power applied to blackbody luminance, in (0, 1] (default 1: physical; smaller compresses
    /// the brightness range of cooling sparks).
    #[serde(default = "default_luminance_exponent")]
    pub luminance_exponent: UnitPositive,
    /// Size multiplier over life (default `[1]`).
    #[serde(default = "default_over_life")]
    pub size_over_life: OverLife,
    /// Light (alpha) multiplier over life (default `[1]`).
    #[serde(default = "default_over_life")]
    pub alpha_over_life: OverLife,
    /// sRGB colours over life of particles without temperature (default: `color` throughout).
    pub color_over_life: Option<ColorsOverLife>,
    /// Fraction of the frame the shutter is open, in [0, 1]: streak length (default 0.5).
    #[serde(default = "default_shutter")]
    pub shutter: Unit,
    /// Light of the wide halo around each sprite relative to its core (default 0).
    #[serde(default = "zero")]
    pub glow: NonNeg,
    /// Width of the halo in sprite σ (default 4).
    #[serde(default = "default_glow_radius")]
    pub glow_radius: Positive,
    /// sRGB colour of colliders (default `[0.42, 0.45, 0.52]`).
    #[serde(default = "default_collider_color", deserialize_with = "exactly")]
    pub collider_color: [Unit; 3],
}

impl Default for RenderTable {
    fn default() -> Self {
        RenderTable {
            width: default_size(),
            height: default_size(),
            view: default_view(),
            color: default_color(),
            background: default_background(),
            radius: default_radius(),
            exposure: default_exposure(),
            white_temperature: default_white(),
            luminance_exponent: default_luminance_exponent(),
            size_over_life: default_over_life(),
            alpha_over_life: default_over_life(),
            color_over_life: None,
            shutter: default_shutter(),
            glow: zero(),
            glow_radius: default_glow_radius(),
            collider_color: default_collider_color(),
        }
    }
}

impl RenderTable {
    /// The render parameters, for frames `frame_dt` seconds apart (image sizes capped to
    /// 1..=8192 px).
    pub fn params(&self, frame_dt: f64) -> super::render::RenderParams {
        let rgb = |c: [Unit; 3]| c.map(|u| u.0);
        super::render::RenderParams {
            width: self.width.clamp(1, 8192),
            height: self.height.clamp(1, 8192),
            view: self.view.map(|v| v.0),
            color: rgb(self.color),
            background: rgb(self.background),
            radius: self.radius.0,
            exposure: self.exposure.0,
            white_temperature: self.white_temperature.0,
            luminance_exponent: self.luminance_exponent.0,
            size_over_life: self.size_over_life.0.clone(),
            alpha_over_life: self.alpha_over_life.0.clone(),
            color_over_life: self
                .color_over_life
                .as_ref()
                .map_or_else(Vec::new, |c| c.0.clone()),
            shutter: self.shutter.0,
            glow: self.glow.0,
            glow_radius: self.glow_radius.0,
            collider_color: rgb(self.collider_color),
            frame_dt,
        }
    }
}

// ---------- emitters ----------

fn default_period() -> Positive {
    Positive(1.0 / 24.0)
}

/// `[[emitter]]`: `rate ± variance` particles every `period` seconds.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterTable {
    /// Mean particles per period (0 ≤ rate ≤ 10⁷).
    pub rate: Rate,
    /// Uniform variation of the count per period (0 ≤ variance ≤ 10⁷, default 0).
    #[serde(default)]
    pub variance: Rate,
    /// Emission period in seconds (default 1/24: Reeves' frame).
    #[serde(default = "default_period")]
    pub period: Positive,
    /// Emission start time (s, default 0).
    #[serde(default = "zero")]
    pub start: NonNeg,
    /// Emission stop time (s, default never).
    pub stop: Option<NonNeg>,
    /// Birth shape.
    #[serde(deserialize_with = "table")]
    pub shape: ShapeTable,
    /// Initial velocity `mean ± spread` (m/s).
    #[serde(default, deserialize_with = "opt_table")]
    pub velocity: Option<VectorDist>,
    /// Initial temperature `mean ± spread` (K).
    #[serde(default, deserialize_with = "opt_table")]
    pub temperature: Option<ScalarDist>,
    /// Lifetime `mean ± spread` (s).
    #[serde(default, deserialize_with = "opt_table")]
    pub lifetime: Option<ScalarDist>,
    /// Radius `mean ± spread` (m).
    #[serde(default, deserialize_with = "opt_table")]
    pub radius: Option<ScalarDist>,
    /// Mass `mean ± spread` (kg), must stay > 0.
    #[serde(default, deserialize_with = "opt_table")]
    pub mass: Option<ScalarDist>,
}

fn zero() -> NonNeg {
    NonNeg(0.0)
}

/// `{ mean = …, spread = … }`: uniform on `[mean − spread, mean + spread]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalarDist {
    /// Mean.
    pub mean: Finite,
    /// Half-width (≥ 0, default 0).
    #[serde(default = "zero")]
    pub spread: NonNeg,
}

/// `{ mean = [x, y, z], spread = [sx, sy, sz] }`: uniform per component.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VectorDist {
    /// Mean.
    pub mean: Vec3,
    /// Half-widths (each ≥ 0, default zeros).
    #[serde(default)]
    pub spread: Option<Vec3>,
}

/// `shape = { kind = "point" | "box" | "sphere" | "disk", … }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ShapeTable {
    /// `{ kind = "point", center }`.
    Point {
        /// The point.
        center: Vec3,
    },
    /// `{ kind = "box", center, half_size }`.
    Box {
        /// Centre.
        center: Vec3,
        /// Half extents (≥ 0).
        half_size: Vec3,
    },
    /// `{ kind = "sphere", center, radius }`.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: NonNeg,
    },
    /// `{ kind = "disk", center, radius, normal }`.
    Disk {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: NonNeg,
        /// Normal (default +y).
        normal: Option<Direction>,
    },
}

/// `[[field]] kind = …`.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FieldTable {
    /// Uniform wind.
    Wind {
        /// Velocity (m/s).
        velocity: Vec3,
    },
    /// A vortex.
    Vortex {
        /// A point on the axis.
        center: Vec3,
        /// Axis direction (default +z, the viewing axis).
        axis: Option<Direction>,
        /// Γ (m²/s).
        strength: Finite,
        /// Core radius (m).
        core: Positive,
    },
    /// Curl-noise turbulence.
    CurlNoise {
        /// Largest wavelength (m).
        scale: Positive,
        /// RMS speed (m/s).
        speed: NonNeg,
        /// Octaves (default 2).
        octaves: Option<u32>,
        /// Waves per octave and component (default 4).
        modes: Option<u32>,
        /// Rate of change of the pattern (1/s, default 1).
        evolution: Option<Finite>,
    },
    /// A rising plume.
    Plume {
        /// A point on the vertical axis.
        center: Vec3,
        /// Radius (m).
        radius: Positive,
        /// Upward speed on the axis (m/s).
        rise: Finite,
    },
}

/// `[[force]] kind = …`.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ForceTable {
    /// Gravity (default g = [0, −9.81, 0]).
    Gravity {
        /// Acceleration (m/s²).
        g: Option<Vec3>,
    },
    /// Linear drag toward the fields' velocity.
    Drag {
        /// k (kg/s).
        k: NonNeg,
    },
    /// Damped spring to an anchor.
    Spring {
        /// Anchor point.
        anchor: Vec3,
        /// Stiffness (N/m).
        stiffness: NonNeg,
        /// Damping (kg/s, default 0).
        damping: Option<NonNeg>,
    },
}

/// `[cooling]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoolingTable {
    /// c (1/s).
    pub rate: NonNeg,
    /// Ambient temperature (K, default 300).
    pub ambient: Option<NonNeg>,
}

/// `[[death]] kind = …`.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum DeathTable {
    /// Age over lifetime.
    Age {},
    /// Temperature below the glow threshold.
    Cold {
        /// Threshold (K).
        threshold: NonNeg,
    },
    /// Leaving the box.
    Region {
        /// Lower corner.
        min: Vec3,
        /// Upper corner.
        max: Vec3,
    },
}

/// `[[collider]] kind = …`.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ColliderTable {
    /// The ground plane y = height.
    Ground {
        /// Height (m, default 0).
        height: Option<Finite>,
        /// Restitution in [0, 1] (default 0.5).
        restitution: Option<Unit>,
        /// Friction in [0, 1] (default 0.1).
        friction: Option<Unit>,
    },
    /// A solid sphere.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius.
        radius: Positive,
        /// Restitution in [0, 1] (default 0.5).
        restitution: Option<Unit>,
        /// Friction in [0, 1] (default 0.1).
        friction: Option<Unit>,
    },
}

/// Every effect and its parameters, as printed by `particles --list-effects`.
pub const EFFECTS: &[(&str, &str, &str)] = &[
    (
        "[scene]",
        "fps, frames, seed, scheme, dt, substeps, fudge, max_substeps, fallback, rtol, atol",
        "timing: fps (24), frames (48), seed (0); scheme: catalogue id (\"rk4\") or, with forces, a splitting method (\"verlet\", \"symplectic-euler\", \"forest-ruth\"); dt: \"frame\" | \"stable\" | \"auto\" | \"adaptive\" | seconds; substeps (1) with dt=\"frame\"; fudge (0.9); max_substeps (16) before \"auto\" switches to fallback (\"backward-euler\"); rtol (1e-3) in [0, 1) and atol (1e-6) > 0 with dt=\"adaptive\" (an embedded pair such as dormand-prince)",
    ),
    (
        "[render]",
        "width, height, view, color, background, radius, exposure, white_temperature, luminance_exponent, size_over_life, alpha_over_life, color_over_life, shutter, glow, glow_radius, collider_color",
        "orthographic x–y view [x_min, x_max, y_min, y_max] (m), 480×480 px; sRGB colours in [0, 1]: color of particles without temperature (white), background (black), collider_color (grey-blue); radius (0.01 m) of the Gaussian sprite (σ = radius/2), added in linear light then tone mapped; exposure (1) multiplies all light; white_temperature (2000 K): the K whose blackbody luminance maps to exposure; luminance_exponent (1, in (0, 1]): blackbody luminance raised to it, hue kept (below 1 compresses a cooling spark's brightness range); size_over_life, alpha_over_life ([1]): multipliers at evenly spaced fractions of age/lifetime, color_over_life: sRGB colours likewise; shutter (0.5): streak along that fraction of the path since the last frame; glow (0): light of a halo glow_radius (4) σ wide; off-view particles are culled",
    ),
    (
        "[[emitter]]",
        "rate, variance, period, start, stop, shape, velocity, temperature, lifetime, radius, mass",
        "rate ± variance particles per period (1/24 s), born at uniform random times in the period; distributions are { mean, spread } (uniform ± spread); writes position and the attributes it sets",
    ),
    ("shape point", "center", "every particle at one point"),
    ("shape box", "center, half_size", "uniform in a box"),
    ("shape sphere", "center, radius", "uniform in a ball"),
    (
        "shape disk",
        "center, radius, normal",
        "uniform on a disk (normal default +y)",
    ),
    (
        "field wind",
        "velocity",
        "uniform u = velocity (m/s); reads position",
    ),
    (
        "field vortex",
        "center, axis, strength, core",
        "u = Γ (a × d⊥)/(|d⊥|² + core²); reads position",
    ),
    (
        "field curl-noise",
        "scale, speed, octaves, modes, evolution",
        "u = ∇×ψ, ψ smooth noise (Bridson 2007), divergence-free; reads position",
    ),
    (
        "field plume",
        "center, radius, rise",
        "rising column u_y = rise·exp(−r²/R²); reads position",
    ),
    (
        "force gravity",
        "g",
        "a = g (default [0, -9.81, 0]); reads/writes velocity",
    ),
    (
        "force drag",
        "k",
        "a = (k/m)(u − v), stiff for large k/m (λ = −k/m); reads velocity, mass, the fields",
    ),
    (
        "force spring",
        "anchor, stiffness, damping",
        "a = −(k/m)(x − anchor) − (c/m) v; reads position, velocity, mass",
    ),
    (
        "[cooling]",
        "rate, ambient",
        "dT/dt = −rate (T − ambient), same scheme as the motion; reads/writes temperature",
    ),
    (
        "death age",
        "",
        "dies when age > lifetime; reads age, lifetime",
    ),
    (
        "death cold",
        "threshold",
        "dies when temperature < threshold (K); reads temperature",
    ),
    (
        "death region",
        "min, max",
        "dies when outside the box; reads position",
    ),
    (
        "collider ground",
        "height, restitution, friction",
        "plane y = height; segment test per substep (no tunnelling)",
    ),
    (
        "collider sphere",
        "center, radius, restitution, friction",
        "solid ball; segment test per substep (no tunnelling)",
    ),
];

/// Byte offset → 1-based (line, column).
fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(offset, |p| offset - p - 1) + 1;
    (line, col)
}

fn is_key_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-'
}

/// The key an error span points at: the span itself when it is a key, else the nearest
/// `key =` before it on its line, else the enclosing table header.
fn key_at(src: &str, start: usize, end: usize) -> String {
    let start = start.min(src.len());
    let end = end.clamp(start, src.len());
    let text = src[start..end].trim();
    if !text.is_empty() && text.chars().all(is_key_char) && src[end..].trim_start().starts_with('=')
    {
        return text.to_string();
    }
    let line_start = src[..start].rfind('\n').map_or(0, |p| p + 1);
    let before = &src[line_start..start];
    if let Some(eq) = before.rfind('=') {
        let k: String = before[..eq]
            .trim_end()
            .chars()
            .rev()
            .take_while(|&c| is_key_char(c))
            .collect();
        if !k.is_empty() {
            return k.chars().rev().collect();
        }
    }
    let trimmed = src[line_start..].lines().next().unwrap_or("").trim();
    if trimmed.starts_with('[') {
        return trimmed.trim_matches(|c| c == '[' || c == ']').to_string();
    }
    // A missing field is reported at the table: find its header above.
    for l in src[..line_start].lines().rev() {
        let l = l.trim();
        if l.starts_with('[') {
            return l.trim_matches(|c| c == '[' || c == ']').to_string();
        }
    }
    String::from("(top level)")
}

/// The values an error message names (`got -1`, `string "lots"`, `floating point `1.5``).
fn named_values(message: &str) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(i) = message.rfind("got ") {
        v.push(message[i + 4..].trim().to_string());
    }
    for (open, close) in [("string \"", '"'), ("`", '`')] {
        if let Some(i) = message.find(open) {
            let rest = &message[i + open.len()..];
            if let Some(j) = rest.find(close) {
                v.push(rest[..j].to_string());
            }
        }
    }
    v
}

fn same_value(text: &str, named: &str) -> bool {
    let t = text.trim().trim_matches('"');
    if t == named {
        return true;
    }
    let num = |s: &str| -> Option<f64> {
        let s = s.trim().replace('_', "");
        match s.as_str() {
            "nan" | "+nan" | "-nan" | "NaN" => Some(f64::NAN),
            "inf" | "+inf" => Some(f64::INFINITY),
            "-inf" => Some(f64::NEG_INFINITY),
            _ => s.parse().ok(),
        }
    };
    match (num(t), num(named)) {
        (Some(a), Some(b)) => (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits(),
        _ => false,
    }
}

/// In a table's text, the key whose value is the one `message` names.
fn key_with_value(text: &str, message: &str) -> Option<(String, usize)> {
    let named = named_values(message);
    if named.is_empty() {
        return None;
    }
    let mut found = None;
    let bytes: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == '=' {
            let mut j = i;
            while j > 0 && bytes[j - 1].is_whitespace() {
                j -= 1;
            }
            let mut k = j;
            while k > 0 && is_key_char(bytes[k - 1]) {
                k -= 1;
            }
            let key: String = bytes[k..j].iter().collect();
            let mut e = i + 1;
            let mut depth = 0i32;
            while e < bytes.len() {
                match bytes[e] {
                    '[' | '{' => depth += 1,
                    ']' | '}' if depth == 0 => break,
                    ']' | '}' => depth -= 1,
                    ',' | '\n' if depth == 0 => break,
                    _ => {}
                }
                e += 1;
            }
            let value: String = bytes[i + 1..e].iter().collect();
            let value = value.split('#').next().unwrap_or("").trim().to_string();
            if !key.is_empty() && named.iter().any(|n| same_value(&value, n)) {
                let byte = text.char_indices().nth(k).map_or(0, |(b, _)| b);
                found = Some((key, byte));
            }
        }
        i += 1;
    }
    found
}

impl Scene {
    /// Parse a scene from `src`; `path` names the file in errors.
    pub fn parse(src: &str, path: &str) -> Result<Scene, SceneError> {
        let scene = Scene::parse_tables(src, path)?;
        let v = scene.render.view.map(|v| v.0);
        if !(v[1] > v[0] && v[3] > v[2]) {
            let at = src.find("view").unwrap_or(0);
            let (line, column) = line_col(src, at);
            return Err(SceneError::Invalid {
                path: path.to_string(),
                line,
                column,
                key: "view".into(),
                message: format!(
                    "must be [x_min, x_max, y_min, y_max] with x_min < x_max and y_min < y_max, got {v:?}"
                ),
            });
        }
        scene.check_values().map_err(|(key, message)| {
            let at = src.find(key).unwrap_or(0);
            let (line, column) = line_col(src, at);
            SceneError::Invalid {
                path: path.to_string(),
                line,
                column,
                key: key.into(),
                message,
            }
        })?;
        Ok(scene)
    }

    /// Ranges that involve more than one value or that serde's types cannot state: an error is
    /// `(key, message)`. Nothing is clamped silently.
    fn check_values(&self) -> Result<(), (&'static str, String)> {
        if self.scene.dt != DtSpec::Adaptive {
            for (key, given) in [
                ("rtol", self.scene.rtol.is_some()),
                ("atol", self.scene.atol.is_some()),
            ] {
                if given {
                    return Err((
                        key,
                        "is a tolerance of dt = \"adaptive\"; set dt = \"adaptive\" or remove it"
                            .into(),
                    ));
                }
            }
        }
        if self.scene.fudge.0 <= 0.0 {
            return Err((
                "fudge",
                format!("must lie in (0, 1], got {}", self.scene.fudge.0),
            ));
        }
        for e in &self.emitter {
            if let Some(m) = e.mass
                && !(m.mean.0 > 0.0 && m.spread.0 < m.mean.0)
            {
                return Err((
                    "mass",
                    format!(
                        "must stay > 0: need mean > 0 and spread < mean, got mean {} spread {}",
                        m.mean.0, m.spread.0
                    ),
                ));
            }
        }
        for f in &self.field {
            if let FieldTable::CurlNoise { octaves, modes, .. } = f {
                if let Some(o) = octaves
                    && !(1..=8).contains(o)
                {
                    return Err(("octaves", format!("must lie in 1..=8, got {o}")));
                }
                if let Some(m) = modes
                    && !(1..=64).contains(m)
                {
                    return Err(("modes", format!("must lie in 1..=64, got {m}")));
                }
            }
        }
        Ok(())
    }

    fn parse_tables(src: &str, path: &str) -> Result<Scene, SceneError> {
        toml::from_str::<Scene>(src).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            let (mut line, mut column) = line_col(src, span.start);
            let mut key = key_at(src, span.start, span.end);
            // Values inside effect tables are read through serde's buffered (internally tagged)
            // path, which reports the table rather than the value: find the key whose value is
            // the one the message names.
            let text = &src[span.start.min(src.len())..span.end.min(src.len())];
            if (text.trim_start().starts_with('[') || text.contains('{'))
                && let Some((k, at)) = key_with_value(text, e.message())
            {
                key = k;
                (line, column) = line_col(src, span.start + at);
            }
            let message = e
                .message()
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .collect::<Vec<_>>()
                .join("; ");
            // serde names missing and unknown fields in the message itself.
            for marker in ["missing field `", "unknown field `"] {
                if let Some(rest) = message.strip_prefix(marker)
                    && let Some(name) = rest.split('`').next()
                {
                    key = name.to_string();
                }
            }
            SceneError::Invalid {
                path: path.to_string(),
                line,
                column,
                key,
                message,
            }
        })
    }

    /// Read and parse a scene file; a `tableau` file is read relative to the scene's folder.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let shown = path.display().to_string();
        let src = crate::io::read_text(path).map_err(|e| SceneError::Io {
            path: shown.clone(),
            message: e.message,
        })?;
        let mut scene = Scene::parse(&src, &shown)?;
        if let Some(t) = &scene.scene.tableau {
            let file = path.parent().unwrap_or(Path::new(".")).join(t);
            let scheme = crate::scheme::from_toml_file(&file).map_err(|e| {
                let at = src.find("tableau").unwrap_or(0);
                let (line, column) = line_col(&src, at);
                SceneError::Invalid {
                    path: shown.clone(),
                    line,
                    column,
                    key: "tableau".into(),
                    message: e.to_string(),
                }
            })?;
            scene.scene.scheme = MethodSpec(scheme.into());
        }
        Ok(scene)
    }

    /// The work and memory a run of `frames` frames may need, bounded from above from the
    /// emitters alone (counts per period, periods, lifetimes with an age death), checked against
    /// the limits before anything is allocated. The error says which limit and by how much.
    pub fn budget(&self, frames: u32) -> Result<Budget, String> {
        if frames == 0 || frames > MAX_FRAMES {
            return Err(format!(
                "{frames} frames: a run has 1 to {MAX_FRAMES} frames"
            ));
        }
        let frame_dt = 1.0 / self.scene.fps.0;
        let t_end = f64::from(frames) * frame_dt;
        let ages = self.death.iter().any(|d| matches!(d, DeathTable::Age {}));
        let mut periods = 0.0;
        // Upper bound of the particles alive at frame k (k = 1..=frames), summed per emitter.
        let mut live = vec![0.0f64; frames as usize];
        for e in &self.emitter {
            let per = (e.rate.0 + e.variance.0 + 1.0).floor();
            let stop = e.stop.map_or(f64::INFINITY, |s| s.0).min(t_end);
            let period = e.period.0;
            let started = |t: f64| -> f64 {
                if t < e.start.0 {
                    0.0
                } else {
                    ((t.min(stop) - e.start.0) / period).floor() + 1.0
                }
            };
            periods += started(t_end);
            let life = match (ages, e.lifetime) {
                (true, Some(l)) => Some(l.mean.0 + l.spread.0),
                _ => None,
            };
            for (k, slot) in live.iter_mut().enumerate() {
                let t = (k + 1) as f64 * frame_dt;
                let born = started(t);
                let alive = match life {
                    Some(l) => born.min(started(t) - started(t - l - period) + 1.0),
                    None => born,
                };
                *slot += per * alive;
            }
        }
        if periods.is_nan() || periods > MAX_PERIODS {
            return Err(format!(
                "the emitters would fill {periods:.3e} emission periods ({frames} frames at fps {:e}); at most {MAX_PERIODS:.0e} are allowed: lengthen `period`, raise `fps` or shorten the run",
                self.scene.fps.0
            ));
        }
        let peak = live.iter().copied().fold(0.0, f64::max);
        if peak.is_nan() || peak > MAX_LIVE as f64 {
            return Err(format!(
                "the emitters could keep up to {peak:.3e} particles alive at once; at most {MAX_LIVE} are allowed: lower `rate`, `variance` or `lifetime`"
            ));
        }
        let particle_frames: f64 = live.iter().sum();
        let bytes = particle_frames * BYTES_PER_PARTICLE as f64;
        if bytes.is_nan() || bytes > MAX_SNAPSHOT_BYTES as f64 {
            return Err(format!(
                "keeping {frames} frames of up to {peak:.3e} particles would need {:.1} GiB; at most {} MiB of frames are kept: fewer frames or particles",
                bytes / f64::from(1u32 << 30),
                MAX_SNAPSHOT_BYTES >> 20
            ));
        }
        Ok(Budget {
            peak_live: peak as u64,
            particle_frames: particle_frames as u64,
        })
    }

    /// The Δt policy of the scene (`"auto"` is `Stable` with the scene's fallback scheme).
    pub fn dt_policy(&self) -> DtPolicy {
        let s = &self.scene;
        match s.dt {
            DtSpec::Frame => DtPolicy::FrameFraction(1.0 / f64::from(s.substeps.max(1))),
            DtSpec::Max(dt) => DtPolicy::Constant(dt),
            DtSpec::Stable | DtSpec::Auto => DtPolicy::Stable,
            DtSpec::Adaptive => DtPolicy::Adaptive {
                rtol: s.rtol.map_or(DEFAULT_RTOL, |r| r.0),
                atol: s.atol.map_or(DEFAULT_ATOL, |a| a.0),
            },
        }
    }

    /// Build the world: `seed` and `scheme` override the file's when given. Returns the world and
    /// notes for the user (Δt policy decisions).
    pub fn build(
        &self,
        seed: Option<u64>,
        scheme: Option<WorldScheme>,
    ) -> Result<(ParticleWorld, Vec<String>), ParticleError> {
        let seed = seed.unwrap_or(self.scene.seed);
        let ambient = self.cooling.and_then(|c| c.ambient).map_or(300.0, |a| a.0);
        let emitters: Vec<Emitter> = self
            .emitter
            .iter()
            .enumerate()
            .map(|(i, e)| build_emitter(e, seed, i as u64))
            .collect();
        let fields: Vec<Box<dyn Field>> = self
            .field
            .iter()
            .enumerate()
            .map(|(i, f)| -> Box<dyn Field> {
                match *f {
                    FieldTable::Wind { velocity } => Box::new(Wind {
                        velocity: velocity.0,
                    }),
                    FieldTable::Vortex {
                        center,
                        axis,
                        strength,
                        core,
                    } => Box::new(Vortex {
                        center: center.0,
                        axis: axis.map_or([0.0, 0.0, 1.0], |a| a.0),
                        strength: strength.0,
                        core: core.0,
                    }),
                    FieldTable::CurlNoise {
                        scale,
                        speed,
                        octaves,
                        modes,
                        evolution,
                    } => Box::new(CurlNoise::new(
                        scale.0,
                        speed.0,
                        octaves.unwrap_or(2).clamp(1, 8),
                        modes.unwrap_or(4).clamp(1, 64),
                        evolution.map_or(1.0, |e| e.0),
                        seed ^ (0x9e37_79b9_7f4a_7c15u64.wrapping_mul(i as u64 + 1)),
                    )),
                    FieldTable::Plume {
                        center,
                        radius,
                        rise,
                    } => Box::new(Plume {
                        center: center.0,
                        radius: radius.0,
                        rise: rise.0,
                    }),
                }
            })
            .collect();
        let forces: Vec<Box<dyn Force>> = self
            .force
            .iter()
            .map(|f| -> Box<dyn Force> {
                match *f {
                    ForceTable::Gravity { g } => Box::new(Gravity {
                        g: g.map_or([0.0, -9.81, 0.0], |g| g.0),
                    }),
                    ForceTable::Drag { k } => Box::new(force::Drag { k: k.0 }),
                    ForceTable::Spring {
                        anchor,
                        stiffness,
                        damping,
                    } => Box::new(force::Spring {
                        anchor: anchor.0,
                        stiffness: stiffness.0,
                        damping: damping.map_or(0.0, |d| d.0),
                    }),
                }
            })
            .collect();
        let cooling = self.cooling.map(|c| Cooling {
            rate: c.rate.0,
            ambient,
        });
        let deaths: Vec<Death> = self
            .death
            .iter()
            .map(|d| match *d {
                DeathTable::Age {} => Death::Age,
                DeathTable::Cold { threshold } => Death::Cold {
                    threshold: threshold.0,
                },
                DeathTable::Region { min, max } => Death::Region {
                    min: min.0,
                    max: max.0,
                },
            })
            .collect();
        let colliders: Vec<Collider> = self
            .collider
            .iter()
            .map(|c| match *c {
                ColliderTable::Ground {
                    height,
                    restitution,
                    friction,
                } => Collider::Ground {
                    height: height.map_or(0.0, |h| h.0),
                    restitution: restitution.map_or(0.5, |r| r.0),
                    friction: friction.map_or(0.1, |f| f.0),
                },
                ColliderTable::Sphere {
                    center,
                    radius,
                    restitution,
                    friction,
                } => Collider::Sphere {
                    center: center.0,
                    radius: radius.0,
                    restitution: restitution.map_or(0.5, |r| r.0),
                    friction: friction.map_or(0.1, |f| f.0),
                },
            })
            .collect();
        let scheme = scheme.unwrap_or_else(|| self.scene.scheme.0.clone());
        let id = scheme.id().to_string();
        let mut world = ParticleWorld::builder(scheme, self.scene.fps.0)
            .emitters(emitters)
            .fields(fields)
            .forces(forces)
            .cooling(cooling)
            .deaths(deaths)
            .colliders(colliders)
            .defaults(Defaults {
                temperature: ambient,
                radius: self.render.radius.0,
            })
            .fudge(self.scene.fudge.0.max(1e-6))
            .build()
            .map_err(|source| ParticleError::Step {
                frame: 0,
                t: 0.0,
                scheme: id,
                source,
            })?;
        let fallback = (self.scene.dt == DtSpec::Auto).then_some(&self.scene.fallback.0);
        let notes =
            world.set_dt_policy(self.dt_policy(), self.scene.max_substeps.max(1), fallback)?;
        Ok((world, notes))
    }
}

fn build_emitter(e: &EmitterTable, seed: u64, stream: u64) -> Emitter {
    let shape = match e.shape {
        ShapeTable::Point { center } => Shape::Point { center: center.0 },
        ShapeTable::Box { center, half_size } => Shape::Box {
            center: center.0,
            half_size: half_size.0.map(f64::abs),
        },
        ShapeTable::Sphere { center, radius } => Shape::Sphere {
            center: center.0,
            radius: radius.0,
        },
        ShapeTable::Disk {
            center,
            radius,
            normal,
        } => Shape::Disk {
            center: center.0,
            radius: radius.0,
            normal: normal.map_or([0.0, 1.0, 0.0], |n| n.0),
        },
    };
    let scalar = |d: &Option<ScalarDist>| {
        d.map(|d| emit::Scalar {
            mean: d.mean.0,
            spread: d.spread.0,
        })
    };
    let mut em = Emitter::new(e.period.0, e.rate.0, e.variance.0, shape, seed, stream);
    em.start = e.start.0;
    em.stop = e.stop.map_or(f64::INFINITY, |s| s.0);
    em.velocity = e.velocity.map(|v| emit::Vector {
        mean: v.mean.0,
        spread: v.spread.map_or([0.0; 3], |s| s.0.map(f64::abs)),
    });
    em.temperature = scalar(&e.temperature);
    em.lifetime = scalar(&e.lifetime);
    em.radius = scalar(&e.radius);
    em.mass = scalar(&e.mass).map(|mut m| {
        // Keep every mass positive.
        m.spread = m.spread.min(0.999 * m.mean.abs());
        m.mean = m.mean.abs().max(1e-9);
        m
    });
    em
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(src: &str) -> SceneError {
        Scene::parse(src, "s.toml").unwrap_err()
    }

    #[test]
    fn unknown_key_names_line_and_key() {
        let e = err("[scene]\nfps = 24\nfsp = 3\n");
        let SceneError::Invalid { line, key, .. } = &e else {
            panic!("{e}")
        };
        assert_eq!((*line, key.as_str()), (3, "fsp"), "{e}");
    }

    #[test]
    fn negative_rate_names_line_and_key() {
        let e = err(
            "[scene]\n\n[[emitter]]\nrate = -2\nshape = { kind = \"point\", center = [0, 0, 0] }\n",
        );
        let SceneError::Invalid { line, key, .. } = &e else {
            panic!("{e}")
        };
        assert_eq!((*line, key.as_str()), (4, "rate"), "{e}");
    }

    #[test]
    fn unknown_effect_kind_is_an_error() {
        let e = err("[scene]\n[[force]]\nkind = \"antigravity\"\n");
        assert!(e.to_string().contains("antigravity"), "{e}");
        let SceneError::Invalid { line, .. } = &e else {
            panic!("{e}")
        };
        assert!(*line >= 2, "{e}");
    }
}
