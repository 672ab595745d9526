//! Rendering particles as glowing dots: blackbody colour from temperature, and frames to SVG,
//! PNG or an animated GIF through plotters.
//!
//! The colour of a particle at temperature T is computed, not looked up in a hand-made gradient:
//! 1. Planck's law `B(λ, T) = 2hc² / λ⁵ / (exp(hc / λkT) − 1)`;
//! 2. integrated against the CIE 1931 2° colour-matching functions `x̄, ȳ, z̄` (the multi-lobe
//!    analytic fit of Wyman, Sloan & Shirley 2013) over 360–830 nm, giving XYZ;
//! 3. XYZ → linear sRGB (IEC 61966-2-1 matrix, D65 white);
//! 4. a Reinhard tone map on luminance `Y ↦ Y / (1 + Y)` after scaling by the exposure, so a
//!    spark's brightness falls with temperature as it cools while its hue shifts from white-yellow
//!    to deep red;
//! 5. the sRGB transfer curve.
//!
//! # References
//! * C. Wyman, P.-P. Sloan, P. Shirley, "Simple analytic approximations to the CIE XYZ color
//!   matching functions", JCGT 2(2), 2013, eq. 2 and table 1.
//! * E. Reinhard et al., "Photographic tone reproduction for digital images", SIGGRAPH 2002.

use super::{Attribute, Collider, ParticleWorld, Particles};
use plotters::coord::Shift;
use plotters::prelude::*;

const H: f64 = 6.626_070_15e-34; // Planck constant (J s)
const C: f64 = 2.997_924_58e8; // speed of light (m/s)
const K: f64 = 1.380_649e-23; // Boltzmann constant (J/K)

/// Piecewise Gaussian `g(λ; μ, σ₁, σ₂)` of Wyman et al.
fn g(x: f64, mu: f64, s1: f64, s2: f64) -> f64 {
    let t = (x - mu) / if x < mu { s1 } else { s2 };
    (-0.5 * t * t).exp()
}

/// The CIE 1931 colour-matching functions at wavelength `nm` (Wyman–Sloan–Shirley multi-lobe fit).
pub fn cie_xyz_bar(nm: f64) -> [f64; 3] {
    let x = 1.056 * g(nm, 599.8, 37.9, 31.0) + 0.362 * g(nm, 442.0, 16.0, 26.7)
        - 0.065 * g(nm, 501.1, 20.4, 26.2);
    let y = 0.821 * g(nm, 568.8, 46.9, 40.5) + 0.286 * g(nm, 530.9, 16.3, 31.1);
    let z = 1.217 * g(nm, 437.0, 11.8, 36.0) + 0.681 * g(nm, 459.0, 26.0, 13.8);
    [x, y, z]
}

/// Planck's spectral radiance `B(λ, T)` (W sr⁻¹ m⁻³) at wavelength `nm` and temperature `t` (K).
pub fn planck(nm: f64, t: f64) -> f64 {
    let l = nm * 1e-9;
    let e = H * C / (l * K * t);
    2.0 * H * C * C / l.powi(5) / e.exp_m1()
}

/// CIE XYZ of a blackbody at `t` kelvin: `∫ B(λ, T) (x̄, ȳ, z̄) dλ` over 360–830 nm (trapezoid,
/// 1 nm; λ in nm, so the unit is W sr⁻¹ m⁻² per 1e-9). Zero for `t ≤ 0`.
pub fn blackbody_xyz(t: f64) -> [f64; 3] {
    if t.is_nan() || t <= 0.0 {
        return [0.0; 3];
    }
    let mut acc = [0.0; 3];
    for i in 0..=470 {
        let nm = 360.0 + f64::from(i);
        let w = if i == 0 || i == 470 { 0.5 } else { 1.0 };
        let b = planck(nm, t) * w * 1e-9;
        let bar = cie_xyz_bar(nm);
        for k in 0..3 {
            acc[k] += b * bar[k];
        }
    }
    acc
}

/// CIE XYZ → linear sRGB (D65).
pub fn xyz_to_linear_srgb(xyz: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = xyz;
    [
        3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z,
        -0.969_266_0 * x + 1.876_010_8 * y + 0.041_556_0 * z,
        0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z,
    ]
}

/// The sRGB transfer curve for one linear component in [0, 1].
pub fn srgb_encode(c: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Tone-map linear sRGB of luminance `y` (already exposed) and encode as 8-bit sRGB.
fn tone_map(rgb: [f64; 3], y: f64) -> [u8; 3] {
    if y <= 0.0 || !y.is_finite() {
        return [0, 0, 0];
    }
    let s = (y / (1.0 + y)) / y;
    let mut c = rgb.map(|v| (v * s).max(0.0));
    let m = c.iter().copied().fold(0.0, f64::max);
    if m > 1.0 {
        c = c.map(|v| v / m);
    }
    c.map(|v| (srgb_encode(v) * 255.0).round() as u8)
}

/// The displayed 8-bit sRGB colour of a blackbody at `t` K: luminance scaled so that
/// `white_temperature` maps to `Y = exposure`, then tone-mapped.
pub fn blackbody_srgb(t: f64, white_temperature: f64, exposure: f64) -> [u8; 3] {
    let w = blackbody_xyz(white_temperature)[1];
    let xyz = blackbody_xyz(t).map(|v| v / w * exposure);
    tone_map(xyz_to_linear_srgb(xyz), xyz[1])
}

/// How to draw a world.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderParams {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// `[x_min, x_max, y_min, y_max]` (m).
    pub view: [f64; 4],
    /// 8-bit sRGB colour of particles without temperature.
    pub color: [u8; 3],
    /// Dot radius (m) when particles have no radius.
    pub radius: f64,
    /// Blackbody exposure.
    pub exposure: f64,
    /// Temperature (K) mapped to luminance `exposure` before tone mapping.
    pub white_temperature: f64,
}

/// Error while drawing or writing a frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct RenderError {
    /// The file being written.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// Draw the particles (and colliders) on `root`; generic over the plotters backend.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    particles: &Particles,
    colliders: &[Collider],
    p: &RenderParams,
) -> Result<(), String> {
    root.fill(&BLACK).map_err(|e| e.to_string())?;
    let [x0, x1, y0, y1] = p.view;
    let sx = f64::from(p.width) / (x1 - x0);
    let sy = f64::from(p.height) / (y1 - y0);
    let px = |x: f64, y: f64| -> (i32, i32) {
        (
            ((x - x0) * sx).round().clamp(-1e6, 1e6) as i32,
            ((y1 - y) * sy).round().clamp(-1e6, 1e6) as i32,
        )
    };
    let grey = RGBColor(60, 60, 60);
    for c in colliders {
        match *c {
            Collider::Ground { height, .. } => {
                let a = px(x0, height);
                let b = px(x1, height);
                root.draw(&PathElement::new(vec![a, b], grey.stroke_width(2)))
                    .map_err(|e| e.to_string())?;
            }
            Collider::Sphere { center, radius, .. } => {
                let r = (radius * sx).round().clamp(1.0, 1e6) as i32;
                root.draw(&Circle::new(
                    px(center[0], center[1]),
                    r,
                    grey.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
            }
        }
    }
    let pos = particles
        .column(Attribute::Position)
        .expect("always stored");
    let temp = particles.column(Attribute::Temperature);
    let rad = particles.column(Attribute::Radius);
    for i in 0..particles.len() {
        let (x, y) = (pos[3 * i], pos[3 * i + 1]);
        let c = match temp {
            Some(t) => blackbody_srgb(t[i], p.white_temperature, p.exposure),
            None => p.color,
        };
        if c == [0, 0, 0] {
            continue;
        }
        let r_m = rad.map_or(p.radius, |r| r[i]);
        let r = (r_m * sx).clamp(1.0, f64::from(p.width.max(p.height)));
        let col = RGBColor(c[0], c[1], c[2]);
        let at = px(x, y);
        if temp.is_some() {
            // A soft halo around the glowing core.
            root.draw(&Circle::new(
                at,
                (3.0 * r).round() as i32,
                col.mix(0.18).filled(),
            ))
            .map_err(|e| e.to_string())?;
        }
        root.draw(&Circle::new(at, r.round().max(1.0) as i32, col.filled()))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Render one frame to an SVG string.
pub fn svg_frame(
    particles: &Particles,
    colliders: &[Collider],
    p: &RenderParams,
) -> Result<String, String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (p.width, p.height)).into_drawing_area();
        draw(&root, particles, colliders, p)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(s)
}

/// Render one frame into a PNG file at `path` (written by plotters' encoder).
pub fn png_frame(
    path: &std::path::Path,
    particles: &Particles,
    colliders: &[Collider],
    p: &RenderParams,
) -> Result<(), String> {
    let root = BitMapBackend::new(path, (p.width, p.height)).into_drawing_area();
    draw(&root, particles, colliders, p)?;
    root.present().map_err(|e| e.to_string())
}

/// Render frames into an animated GIF at `path`, `delay_ms` per frame.
pub fn gif_frames(
    path: &std::path::Path,
    frames: &[Particles],
    colliders: &[Collider],
    p: &RenderParams,
    delay_ms: u32,
) -> Result<(), String> {
    let root = BitMapBackend::gif(path, (p.width, p.height), delay_ms)
        .map_err(|e| e.to_string())?
        .into_drawing_area();
    for f in frames {
        draw(&root, f, colliders, p)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(())
}

impl ParticleWorld {
    /// Snapshot of the particles for rendering later.
    pub fn snapshot(&self) -> Particles {
        self.particles.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chromaticity (x, y) of a blackbody.
    fn chroma(t: f64) -> (f64, f64) {
        let [x, y, z] = blackbody_xyz(t);
        (x / (x + y + z), y / (x + y + z))
    }

    #[test]
    fn blackbody_chromaticity_lies_on_the_planckian_locus() {
        // Planckian locus (CIE 1931 2°), e.g. Wyszecki & Stiles table 1(3.1): 2000 K (0.5267,
        // 0.4133), 6500 K (0.3135, 0.3236). The analytic CMF fit is good to a few 1e-3.
        for (t, x, y) in [(2000.0, 0.5267, 0.4133), (6500.0, 0.3135, 0.3236)] {
            let (cx, cy) = chroma(t);
            assert!(
                (cx - x).abs() < 5e-3 && (cy - y).abs() < 5e-3,
                "{t} K: ({cx}, {cy})"
            );
        }
    }

    #[test]
    fn cooling_spark_goes_from_yellow_white_to_red_and_dims() {
        let hot = blackbody_srgb(2500.0, 1000.0, 1.0);
        let cool = blackbody_srgb(1000.0, 1000.0, 1.0);
        assert!(hot[0] >= hot[1] && hot[1] > hot[2], "{hot:?}");
        assert!(cool[0] > cool[1] && cool[1] >= cool[2], "{cool:?}");
        let sum = |c: [u8; 3]| u32::from(c[0]) + u32::from(c[1]) + u32::from(c[2]);
        assert!(sum(hot) > sum(cool));
        // Near D65 a blackbody looks neutral: 6500 K has nearly equal linear channels.
        let [r, g, b] = xyz_to_linear_srgb(blackbody_xyz(6500.0));
        assert!(
            (r / g - 1.0).abs() < 0.08 && (b / g - 1.0).abs() < 0.08,
            "{r} {g} {b}"
        );
    }

    #[test]
    fn planck_peak_follows_wien() {
        // Wien: λ_max T = 2.897771955e-3 m K.
        let t = 5000.0;
        let peak = (200..2000)
            .map(f64::from)
            .max_by(|&a, &b| planck(a, t).total_cmp(&planck(b, t)))
            .unwrap();
        assert!((peak - 2.897_771_955e-3 / t * 1e9).abs() <= 1.0, "{peak}");
    }
}
