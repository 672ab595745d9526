//! The interactive stability explorer: the analysis exported as data for a web page, and the page.
//!
//! [`explorer_data`] gathers, for every catalogue scheme, `R = P/Q` as coefficients, the polished
//! boundary of the stability region `|R(z)| ≤ 1` and its filled rings (from
//! [`crate::analysis::region`]), and the stability limits; modified Euler as a family over a
//! continuous α (its R's coefficients as functions of α, [`FamilyData`]); and the `z = λΔt`
//! eigenvalues of the shipped particle scenes. For the catalogue schemes the page ([`page`])
//! only evaluates `P/Q` at the reader's point and draws; for the family, at the reader's α, it
//! also traces `|R| = 1` itself (marching squares on `ln|R|`, each crossing bisected onto the
//! curve) and finds the axis limits by marching and bisection — the browser test checks both
//! against the library.
//!
//! ```
//! let data = stepwise::explore::explorer_data().unwrap();
//! let rk4 = data.schemes.iter().find(|s| s.id == "rk4").unwrap();
//! assert_eq!(rk4.numerator.len(), 5); // 1 + z + z²/2 + z³/6 + z⁴/24
//! assert!(!rk4.boundary.is_empty());
//! ```

pub mod page;
mod thin;

use crate::analysis::region::{Bounds, stability_region};
use crate::analysis::{
    Limit, StabilityFunction, imag_stability_limit, is_a_stable, is_l_stable, monotone_limit,
    real_stability_limit,
};
use crate::error::Error;
use crate::scheme::Scheme;
use num_complex::Complex64;
use serde::Serialize;

pub use thin::thin_polyline;

/// The box of the z-plane every region is computed in (and the explorer shows): re × im.
pub const VIEW: ([f64; 2], [f64; 2]) = ([-6.0, 2.0], [-4.0, 4.0]);

/// Grid cells along each side of [`VIEW`] for the region computation (the boundary points are
/// polished onto `|R| = 1` whatever the grid).
pub const RESOLUTION: usize = 200;

/// Points of a polyline closer than this to the chord of their neighbours are dropped
/// (Douglas–Peucker): 1/40 000 of the view, far below a pixel. Kept points stay polished.
pub const THIN_TOLERANCE: f64 = 8.0 / 40_000.0;

/// Boundary coordinates are written with this many decimals (10⁻⁶ is below 10⁻⁴ of a pixel).
pub const DECIMALS: i32 = 6;

/// The α range of the modified Euler slider: the family is defined for 0 < α ≤ 1.
pub const FAMILY_RANGE: [f64; 2] = [0.01, 1.0];

/// The default α of modified Euler (the catalogue's `modified-euler`).
pub const FAMILY_DEFAULT: f64 = 2.0 / 3.0;

/// Grid cells along the longer side of [`VIEW`] on which the page traces the family's boundary
/// `|R| = 1` itself (each crossing is bisected onto the curve along its grid edge).
pub const FAMILY_RESOLUTION: usize = 160;

/// The shipped scenes whose eigenvalues the particle chapter's explorer shows.
const SCENES: [(&str, &str); 1] = [(
    "scenes/stiff-drag.toml",
    include_str!("../../scenes/stiff-drag.toml"),
)];

/// One scheme as the explorer sees it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SchemeData {
    /// The scheme id (`rk4`, `modified-euler:alpha=0.6`).
    pub id: String,
    /// The display name.
    pub name: String,
    /// True when every stage is explicit.
    pub explicit: bool,
    /// v-evaluations per step (stage solves for implicit schemes).
    pub evaluations_per_step: usize,
    /// Coefficients of P in increasing powers of z.
    pub numerator: Vec<f64>,
    /// Coefficients of Q in increasing powers of z.
    pub denominator: Vec<f64>,
    /// Largest r with |R| ≤ 1 on [−r, 0] (`null` when unbounded).
    pub real_stability_limit: Limit,
    /// Largest y with |R| ≤ 1 on [−iy, iy] (`null` when unbounded).
    pub imag_stability_limit: Limit,
    /// Largest r with 0 ≤ R ≤ 1 on [−r, 0] (`null` when unbounded).
    pub monotone_limit: Limit,
    /// |R| ≤ 1 on the left half-plane.
    pub a_stable: bool,
    /// A-stable and R(∞) = 0.
    pub l_stable: bool,
    /// The polished boundary `|R| = 1` in [`VIEW`]: polylines of `[re, im]` (closed loops repeat
    /// their first point), thinned by [`thin_polyline`].
    pub boundary: Vec<Vec<[f64; 2]>>,
    /// Closed rings whose interior (non-zero winding) is the stable part of [`VIEW`].
    pub rings: Vec<Vec<[f64; 2]>>,
}

/// Modified Euler over α, for any α: R's coefficients as functions of α, from which the page
/// evaluates `R(z)`, traces `|R| = 1` and finds the axis limits at the reader's α.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyData {
    /// The family's catalogue id (`modified-euler`).
    pub id: String,
    /// The display name.
    pub name: String,
    /// The parameter's name (`alpha`).
    pub parameter: String,
    /// The slider's range ([`FAMILY_RANGE`]).
    pub range: [f64; 2],
    /// The default α ([`FAMILY_DEFAULT`]).
    pub default: f64,
    /// P's coefficients as affine functions of α: coefficient k is `c[k][0] + c[k][1]·α`
    /// (from the library's exact R at α = 1/2 and α = 1, checked at α = 2/3).
    pub numerator: Vec<[f64; 2]>,
    /// Q's coefficients (the family is explicit: `[1]`).
    pub denominator: Vec<f64>,
    /// Grid cells for the page's own trace of `|R| = 1` ([`FAMILY_RESOLUTION`]).
    pub resolution: usize,
}

/// A particle scene's eigenvalues λ (per second) and frame Δt.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneData {
    /// The scene's name (`stiff-drag`).
    pub id: String,
    /// Eigenvalues of the scene's Jacobian as `[re, im]`, 1/s.
    pub eigenvalues: Vec<[f64; 2]>,
    /// Index of the eigenvalue of largest modulus (the one that limits Δt).
    pub limiting: usize,
    /// The frame Δt = 1/fps, s.
    pub frame_dt: f64,
}

/// Everything the explorer page needs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExplorerData {
    /// The box of the z-plane: `{"re": [min, max], "im": [min, max]}`.
    pub view: ViewData,
    /// The catalogue schemes except modified Euler (see `family`).
    pub schemes: Vec<SchemeData>,
    /// Modified Euler as a family over α.
    pub family: FamilyData,
    /// The particle scenes.
    pub scenes: Vec<SceneData>,
}

/// The box of the z-plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ViewData {
    /// Real range.
    pub re: [f64; 2],
    /// Imaginary range.
    pub im: [f64; 2],
}

fn round(v: f64) -> f64 {
    let k = 10f64.powi(DECIMALS);
    (v * k).round() / k
}

fn polyline(points: &[Complex64]) -> Vec<[f64; 2]> {
    thin_polyline(points, THIN_TOLERANCE)
        .into_iter()
        .map(|z| [round(z.re), round(z.im)])
        .collect()
}

fn closed(points: &[Complex64]) -> Vec<Complex64> {
    let mut v = points.to_vec();
    if let Some(&first) = v.first() {
        v.push(first);
    }
    v
}

/// The explorer's view of one scheme: R, limits, and its region in [`VIEW`].
pub fn scheme_data(scheme: &Scheme) -> Result<SchemeData, Error> {
    let r = StabilityFunction::from_tableau(scheme.tableau());
    let bounds = Bounds::new((VIEW.0[0], VIEW.0[1]), (VIEW.1[0], VIEW.1[1]))?;
    let region = stability_region(|z| r.amplification(z), bounds, RESOLUTION);
    let boundary = region
        .boundary
        .iter()
        .map(|c| {
            if c.closed {
                polyline(&closed(&c.points))
            } else {
                polyline(&c.points)
            }
        })
        .collect();
    let rings = region
        .rings
        .iter()
        .map(|ring| polyline(&closed(ring)))
        .collect();
    Ok(SchemeData {
        id: scheme.id().to_string(),
        name: scheme.name().to_string(),
        explicit: scheme.is_explicit(),
        evaluations_per_step: scheme.evaluations_per_step(),
        numerator: r.numerator().coeffs().to_vec(),
        denominator: r.denominator().coeffs().to_vec(),
        real_stability_limit: real_stability_limit(&r),
        imag_stability_limit: imag_stability_limit(&r),
        monotone_limit: monotone_limit(&r),
        a_stable: is_a_stable(&r),
        l_stable: is_l_stable(&r),
        boundary,
        rings,
    })
}

/// Modified Euler's R as affine functions of α, from the library's exact R.
pub fn family_data() -> Result<FamilyData, Error> {
    use crate::scheme::exact::Exact;
    let exact_p = |alpha: Exact| -> Result<Vec<Exact>, Error> {
        let s = crate::scheme::modified_euler_exact(alpha)?;
        let r = StabilityFunction::from_tableau(s.tableau());
        let (p, q) = r
            .exact()
            .ok_or_else(|| Error::Input("modified Euler: no exact R".into()))?;
        if q.degree() != Some(0) {
            return Err(Error::Input("modified Euler: R is not a polynomial".into()));
        }
        Ok(p.coeffs().to_vec())
    };
    let (half, one) = (exact_p(Exact::frac(1, 2))?, exact_p(Exact::one())?);
    let n = half.len().max(one.len());
    let at = |v: &[Exact], k: usize| v.get(k).cloned().unwrap_or_else(Exact::zero);
    // c(α) = c(1/2) + 2 (c(1) − c(1/2)) (α − 1/2) = (2 c(1/2) − c(1)) + 2 (c(1) − c(1/2)) α.
    let affine: Vec<(Exact, Exact)> = (0..n)
        .map(|k| {
            let (h, o) = (at(&half, k), at(&one, k));
            let slope = &Exact::int(2) * &(&o - &h);
            (&(&Exact::int(2) * &h) - &o, slope)
        })
        .collect();
    let check = exact_p(Exact::frac(2, 3))?;
    for (k, (c0, c1)) in affine.iter().enumerate() {
        if (c0 + &(c1 * &Exact::frac(2, 3))) != at(&check, k) {
            return Err(Error::Input("modified Euler: R is not affine in α".into()));
        }
    }
    Ok(FamilyData {
        id: "modified-euler".into(),
        name: "Modified Euler".into(),
        parameter: "alpha".into(),
        range: FAMILY_RANGE,
        default: FAMILY_DEFAULT,
        numerator: affine
            .iter()
            .map(|(a, b)| [a.to_f64(), b.to_f64()])
            .collect(),
        denominator: vec![1.0],
        resolution: FAMILY_RESOLUTION,
    })
}

/// A scene's eigenvalues and frame Δt, from the scene file as the particle runner builds it.
pub fn scene_data(src: &str, path: &str) -> Result<SceneData, Error> {
    let scene =
        crate::particles::Scene::parse(src, path).map_err(|e| Error::Input(e.to_string()))?;
    let (world, _) = scene
        .build(None, None)
        .map_err(|e| Error::Input(e.to_string()))?;
    let ev = world.eigenvalues();
    let limiting = (0..ev.len())
        .max_by(|&a, &b| ev[a].norm().total_cmp(&ev[b].norm()))
        .ok_or_else(|| Error::Input(format!("{path}: the scene has no eigenvalues")))?;
    let id = std::path::Path::new(path)
        .file_stem()
        .map_or_else(|| path.to_string(), |s| s.to_string_lossy().into_owned());
    Ok(SceneData {
        id,
        eigenvalues: ev.iter().map(|z| [z.re, z.im]).collect(),
        limiting,
        frame_dt: world.frame_dt(),
    })
}

/// The whole data set: every catalogue scheme, the modified Euler family, the shipped scenes.
pub fn explorer_data() -> Result<ExplorerData, Error> {
    let schemes = crate::scheme::catalogue()
        .iter()
        .filter(|s| !s.id().starts_with("modified-euler"))
        .map(scheme_data)
        .collect::<Result<Vec<_>, Error>>()?;
    let scenes = SCENES
        .iter()
        .map(|(path, src)| scene_data(src, path))
        .collect::<Result<Vec<_>, Error>>()?;
    Ok(ExplorerData {
        view: ViewData {
            re: VIEW.0,
            im: VIEW.1,
        },
        schemes,
        family: family_data()?,
        scenes,
    })
}

/// The data as compact JSON, safe to place inside an HTML `<script>` element (`</` is escaped).
pub fn data_json(data: &ExplorerData) -> Result<String, Error> {
    let s = serde_json::to_string(data).map_err(|e| Error::Input(e.to_string()))?;
    Ok(s.replace("</", "<\\/"))
}
