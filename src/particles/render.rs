//! Rendering particles as light: Gaussian sprites added in linear light, blackbody colour from
//! temperature, motion streaks, a tone map, then PNG, SVG (holding the PNG) or an animated GIF.
//!
//! A frame is built in linear light ([`Image`]): the background, the colliders as lit opaque
//! solids, then every particle *added* as a soft radial sprite (a Gaussian of σ = radius / 2,
//! plus an optional wide halo, `glow`). A fast particle is drawn as the motion-blurred image of
//! its sprite: a streak along the last `shutter` of its path since the previous frame, its light
//! spread over the streak's length. The path is the straight segment from the previous frame's
//! position (particles matched by id), not the substep path; a particle born during the frame
//! streaks along its velocity, if it has one. Sprites entirely outside the view are culled, never
//! clamped onto the border. Size, alpha and colour may change over life (`age / lifetime`).
//!
//! The colour of a particle at temperature T is computed, not looked up in a hand-made gradient:
//! 1. Planck's law `B(λ, T) = 2hc² / λ⁵ / (exp(hc / λkT) − 1)`;
//! 2. integrated against the CIE 1931 2° colour-matching functions `x̄, ȳ, z̄` (the multi-lobe
//!    analytic fit of Wyman, Sloan & Shirley 2013) over 360–830 nm, giving XYZ;
//! 3. XYZ → linear sRGB (IEC 61966-2-1 matrix, D65 white), scaled so that a blackbody at
//!    `white_temperature` has luminance `Y = exposure`.
//!
//! The summed light is tone mapped per channel ([`tone_map`]: identity to 0.8, then an
//! exponential shoulder), so a hot, over-exposed spark runs to yellow-white while a cooling one
//! dims to red, and encoded with the sRGB transfer curve.
//!
//! # References
//! * C. Wyman, P.-P. Sloan, P. Shirley, "Simple analytic approximations to the CIE XYZ color
//!   matching functions", JCGT 2(2), 2013, eq. 2 and table 1.
//! * W. T. Reeves, "Particle systems", SIGGRAPH 1983 (motion-blurred particles as streaks).

use super::{Attribute, Collider, ParticleWorld, Particles};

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

/// The soft-knee tone map of one exposed linear channel: the identity up to [`KNEE`], then an
/// exponential shoulder that reaches 1 only in the limit (C¹ at the knee). Channels saturate
/// separately, so an over-exposed orange spark runs to yellow-white, as it does on film, while a
/// single particle of a plain colour keeps exactly that colour.
pub fn tone_map(x: f64) -> f64 {
    if !x.is_finite() {
        return if x > 0.0 { 1.0 } else { 0.0 };
    }
    if x <= KNEE {
        return x.max(0.0);
    }
    let w = 1.0 - KNEE;
    KNEE + w * (1.0 - (-(x - KNEE) / w).exp())
}

/// Where [`tone_map`] leaves the identity.
pub const KNEE: f64 = 0.8;

/// The sRGB decoding curve (8-bit-style component in [0, 1] → linear light).
pub fn srgb_decode(c: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light (exposed, before tone mapping) → displayed 8-bit sRGB. Luminance beyond 1
/// spills [`SPILL`] of its excess into every channel before [`tone_map`] (as an over-exposed
/// highlight bleeds on film), so an over-exposed colour runs to white rather than to its
/// clipped, fully saturated hue, while a saturated but not over-bright red stays red.
pub fn display(rgb: [f64; 3]) -> [u8; 3] {
    let spill = SPILL * (luminance(rgb) - 1.0).max(0.0);
    rgb.map(|v| (srgb_encode(tone_map(v + spill)) * 255.0).round() as u8)
}

/// The fraction of over-exposed luminance ([`display`]) added to every channel.
pub const SPILL: f64 = 0.5;

/// The luminance `Y` of linear sRGB (Rec. 709 weights).
pub fn luminance(rgb: [f64; 3]) -> f64 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

/// Linear sRGB of a blackbody at `t` K, scaled so that a blackbody at `white_temperature` has
/// luminance `Y = exposure`; out-of-gamut (negative) components are clipped to 0.
pub fn blackbody_linear(t: f64, white_temperature: f64, exposure: f64) -> [f64; 3] {
    let w = blackbody_xyz(white_temperature)[1];
    if w <= 0.0 || !w.is_finite() {
        return [0.0; 3];
    }
    let xyz = blackbody_xyz(t).map(|v| v / w * exposure);
    xyz_to_linear_srgb(xyz).map(|v| v.max(0.0))
}

/// The displayed 8-bit sRGB colour of one isolated blackbody sprite's centre at `t` K:
/// [`blackbody_linear`] then [`display`].
pub fn blackbody_srgb(t: f64, white_temperature: f64, exposure: f64) -> [u8; 3] {
    display(blackbody_linear(t, white_temperature, exposure))
}

/// How to draw a world: the `[render]` table of a scene, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderParams {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// `[x_min, x_max, y_min, y_max]` (m).
    pub view: [f64; 4],
    /// sRGB colour (components in [0, 1]) of particles without temperature.
    pub color: [f64; 3],
    /// sRGB background colour.
    pub background: [f64; 3],
    /// Sprite radius (m) of particles without a radius attribute.
    pub radius: f64,
    /// Exposure: multiplies all particle light before tone mapping.
    pub exposure: f64,
    /// Temperature (K) whose blackbody luminance maps to `Y = exposure`.
    pub white_temperature: f64,
    /// A blackbody sprite's luminance (relative to `white_temperature`'s) is raised to this
    /// power, hue kept: 1 is physical; below 1 compresses the enormous brightness range of a
    /// cooling spark (10⁴ between 1900 K and 1000 K) so hot and cool sparks both show.
    pub luminance_exponent: f64,
    /// Size multiplier over life (age / lifetime), evenly spaced keys, piecewise linear.
    pub size_over_life: Vec<f64>,
    /// Alpha (light multiplier) over life, evenly spaced keys.
    pub alpha_over_life: Vec<f64>,
    /// sRGB colour over life for particles without temperature (empty: `color`).
    pub color_over_life: Vec<[f64; 3]>,
    /// Fraction of the frame the shutter is open: a particle is drawn as a streak along the
    /// last `shutter` of its path from the previous frame (0: dots).
    pub shutter: f64,
    /// Light of the wide halo around each sprite, relative to its core.
    pub glow: f64,
    /// Halo width in units of the core's Gaussian σ.
    pub glow_radius: f64,
    /// sRGB colour of colliders.
    pub collider_color: [f64; 3],
    /// The frame time (s): a particle born during the frame streaks along its velocity.
    pub frame_dt: f64,
}

impl Default for RenderParams {
    fn default() -> Self {
        RenderParams {
            width: 480,
            height: 480,
            view: [-1.0, 1.0, -0.2, 1.8],
            color: [1.0; 3],
            background: [0.0; 3],
            radius: 0.01,
            exposure: 1.0,
            white_temperature: 2000.0,
            luminance_exponent: 1.0,
            size_over_life: vec![1.0],
            alpha_over_life: vec![1.0],
            color_over_life: Vec::new(),
            shutter: 0.5,
            glow: 0.0,
            glow_radius: 4.0,
            collider_color: [0.42, 0.45, 0.52],
            frame_dt: 1.0 / 24.0,
        }
    }
}

/// Evenly spaced keys over life `u ∈ [0, 1]`, interpolated linearly (one key: constant).
pub fn over_life<const N: usize>(keys: &[[f64; N]], u: f64) -> Option<[f64; N]> {
    let n = keys.len();
    if n == 0 {
        return None;
    }
    if n == 1 || !u.is_finite() {
        return Some(keys[0]);
    }
    let s = u.clamp(0.0, 1.0) * (n - 1) as f64;
    let i = (s.floor() as usize).min(n - 2);
    let f = s - i as f64;
    Some(std::array::from_fn(|c| {
        keys[i][c] + f * (keys[i + 1][c] - keys[i][c])
    }))
}

fn over_life_scalar(keys: &[f64], u: f64) -> f64 {
    let k: Vec<[f64; 1]> = keys.iter().map(|&v| [v]).collect();
    over_life(&k, u).map_or(1.0, |v| v[0])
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

/// A frame in linear light: `width × height` RGB triples, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Linear-light RGB per pixel (exposed, before tone mapping).
    pub light: Vec<[f64; 3]>,
}

/// What [`render`] drew: how many particles were culled (entirely outside the view, or at a
/// non-finite position) and how many were drawn as streaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Drawn {
    /// Particles splatted.
    pub drawn: usize,
    /// Particles skipped: their sprite does not touch the image, or their position is not finite.
    pub culled: usize,
    /// Drawn particles whose streak is longer than their sprite's σ.
    pub streaks: usize,
}

impl Image {
    /// An image filled with one linear colour.
    pub fn filled(width: u32, height: u32, rgb: [f64; 3]) -> Image {
        Image {
            width,
            height,
            light: vec![rgb; width as usize * height as usize],
        }
    }

    /// Add light `rgb` spread by a Gaussian of `sigma` px around the segment `a → b` (pixel
    /// coordinates): the motion-blurred image of a Gaussian sprite moving from a to b, its
    /// energy spread over the streak (the centre of a dot has peak `rgb`). Pixels outside the
    /// image are never touched. Returns false when nothing of the sprite lies in the image.
    pub fn splat(&mut self, a: [f64; 2], b: [f64; 2], sigma: f64, rgb: [f64; 3]) -> bool {
        let reach = 3.0 * sigma;
        let (lo_x, hi_x) = (a[0].min(b[0]) - reach, a[0].max(b[0]) + reach);
        let (lo_y, hi_y) = (a[1].min(b[1]) - reach, a[1].max(b[1]) + reach);
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        if !(hi_x > 0.0 && lo_x < w && hi_y > 0.0 && lo_y < h && sigma > 0.0) {
            return false;
        }
        let i0 = lo_x.max(0.0).floor() as usize;
        let i1 = (hi_x.min(w).ceil() as usize).min(self.width as usize);
        let j0 = lo_y.max(0.0).floor() as usize;
        let j1 = (hi_y.min(h).ceil() as usize).min(self.height as usize);
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        // Energy per unit length of the streak: a dot's energy, spread over its length.
        let foot = (2.0 * std::f64::consts::PI).sqrt() * sigma;
        let gain = foot / (foot + len2.sqrt());
        let k = -0.5 / (sigma * sigma);
        let mut touched = false;
        for j in j0..j1 {
            let py = j as f64 + 0.5;
            for i in i0..i1 {
                let px = i as f64 + 0.5;
                let (qx, qy) = (px - a[0], py - a[1]);
                let t = if len2 > 0.0 {
                    ((qx * d[0] + qy * d[1]) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (ex, ey) = (qx - t * d[0], qy - t * d[1]);
                let r2 = ex * ex + ey * ey;
                if r2 > reach * reach {
                    continue;
                }
                let g = gain * (k * r2).exp();
                let px = &mut self.light[j * self.width as usize + i];
                for c in 0..3 {
                    px[c] += g * rgb[c];
                }
                touched = true;
            }
        }
        touched
    }

    /// Composite an opaque surface over the image: `coverage(px, py)` in [0, 1] and its linear
    /// colour at each pixel centre.
    fn cover(&mut self, mut shade: impl FnMut(f64, f64) -> Option<(f64, [f64; 3])>) {
        let w = self.width as usize;
        for (k, px) in self.light.iter_mut().enumerate() {
            let (x, y) = ((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
            if let Some((a, c)) = shade(x, y) {
                let a = a.clamp(0.0, 1.0);
                for ch in 0..3 {
                    px[ch] = (1.0 - a) * px[ch] + a * c[ch];
                }
            }
        }
    }

    /// Tone map and encode: 8-bit sRGB, 3 bytes per pixel, row-major.
    pub fn to_srgb8(&self) -> Vec<u8> {
        self.light.iter().flat_map(|&p| display(p)).collect()
    }
}

/// Maps world coordinates (m) to pixel coordinates (y down).
#[derive(Debug, Clone, Copy)]
struct View {
    x0: f64,
    y1: f64,
    sx: f64,
    sy: f64,
}

impl View {
    fn new(p: &RenderParams) -> View {
        let [x0, x1, y0, y1] = p.view;
        View {
            x0,
            y1,
            sx: f64::from(p.width) / (x1 - x0),
            sy: f64::from(p.height) / (y1 - y0),
        }
    }
    fn px(&self, x: f64, y: f64) -> [f64; 2] {
        [(x - self.x0) * self.sx, (self.y1 - y) * self.sy]
    }
    fn world(&self, px: f64, py: f64) -> (f64, f64) {
        (self.x0 + px / self.sx, self.y1 - py / self.sy)
    }
}

/// Draw the colliders as lit solids: the ground as a band below its plane with a brighter rim,
/// each sphere as a shaded disk (light from the upper left), edges anti-aliased over one pixel.
fn draw_colliders(img: &mut Image, colliders: &[Collider], view: View, p: &RenderParams) {
    let base = p.collider_color.map(srgb_decode);
    let light = {
        let l: [f64; 3] = [-0.45, 0.75, 0.5];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    for c in colliders {
        match *c {
            Collider::Ground { height, .. } => {
                let line = view.px(0.0, height)[1];
                img.cover(|_, py| {
                    let below = py - line; // px below the plane
                    if below < -1.5 {
                        return None;
                    }
                    let cov = (below + 0.5).clamp(0.0, 1.0);
                    // A bright rim on the surface, the ground darkening with depth.
                    let rim = (-(below * below) / 2.0).exp();
                    let fade = 0.55 + 0.45 * (-below.max(0.0) / 40.0).exp();
                    let col = base.map(|b| b * fade + 0.25 * rim);
                    Some((cov.max(0.8 * rim), col))
                });
            }
            Collider::Sphere { center, radius, .. } => {
                let [cx, cy] = view.px(center[0], center[1]);
                let r_px = radius * view.sx;
                let ry_px = radius * view.sy;
                if !(cx + r_px > 0.0
                    && cx - r_px < f64::from(img.width)
                    && cy + ry_px > 0.0
                    && cy - ry_px < f64::from(img.height))
                {
                    continue;
                }
                img.cover(|px, py| {
                    let (x, y) = view.world(px, py);
                    let (dx, dy) = ((x - center[0]) / radius, (y - center[1]) / radius);
                    let q = dx * dx + dy * dy;
                    let edge_px = (1.0 - q.sqrt()) * r_px; // px inside the rim
                    if edge_px < -1.0 {
                        return None;
                    }
                    let dz = (1.0 - q.min(1.0)).sqrt();
                    let lambert = (dx * light[0] + dy * light[1] + dz * light[2]).max(0.0);
                    let shade = 0.25 + 0.9 * lambert;
                    Some(((edge_px + 0.5).clamp(0.0, 1.0), base.map(|b| b * shade)))
                });
            }
        }
    }
}

/// Render one frame in linear light: background, colliders, then every particle added as a
/// Gaussian sprite (σ = radius / 2, so the visible dot has about the given radius), streaked
/// along the last `shutter` of its path since `prev` (the previous frame's particles, matched
/// by id; a particle born during the frame streaks along its velocity, if it has one), with a
/// wide halo of `glow`. Particles with a temperature emit their blackbody colour; the others
/// `color` (or `color_over_life`). Particles whose sprite does not touch the image are culled.
pub fn render(
    now: &Particles,
    prev: Option<&Particles>,
    colliders: &[Collider],
    p: &RenderParams,
) -> (Image, Drawn) {
    let mut img = Image::filled(p.width, p.height, p.background.map(srgb_decode));
    let view = View::new(p);
    draw_colliders(&mut img, colliders, view, p);
    let pos = now.column(Attribute::Position).expect("always stored");
    let temp = now.column(Attribute::Temperature);
    let rad = now.column(Attribute::Radius);
    let vel = now.column(Attribute::Velocity);
    let life = match (now.column(Attribute::Age), now.column(Attribute::Lifetime)) {
        (Some(a), Some(l)) => Some((a, l)),
        _ => None,
    };
    let before = previous_positions(now, prev);
    let color = p.color.map(srgb_decode);
    let colors: Vec<[f64; 3]> = p
        .color_over_life
        .iter()
        .map(|c| c.map(srgb_decode))
        .collect();
    let mut drawn = Drawn::default();
    for i in 0..now.len() {
        let at = [pos[3 * i], pos[3 * i + 1]];
        if !(at[0].is_finite() && at[1].is_finite()) {
            drawn.culled += 1;
            continue;
        }
        let u = life.map_or(0.0, |(a, l)| {
            if l[i].is_finite() && l[i] > 0.0 {
                a[i] / l[i]
            } else {
                0.0
            }
        });
        let alpha = over_life_scalar(&p.alpha_over_life, u).max(0.0);
        let size = over_life_scalar(&p.size_over_life, u).max(0.0);
        let rgb = match temp {
            Some(t) => {
                let c = blackbody_linear(t[i], p.white_temperature, 1.0);
                let y = luminance(c);
                if y > 0.0 {
                    let k = y.powf(p.luminance_exponent - 1.0);
                    c.map(|v| v * k)
                } else {
                    c
                }
            }
            None => over_life(&colors, u).unwrap_or(color),
        }
        .map(|c| c * alpha * p.exposure);
        let r_m = rad.map_or(p.radius, |r| r[i]) * size;
        let sigma = (0.5 * r_m * view.sx).max(0.5);
        let from = before[i]
            .or_else(|| {
                vel.map(|v| {
                    [
                        at[0] - v[3 * i] * p.frame_dt,
                        at[1] - v[3 * i + 1] * p.frame_dt,
                    ]
                })
            })
            .filter(|q| q[0].is_finite() && q[1].is_finite())
            .map_or(at, |q| {
                let s = p.shutter.clamp(0.0, 1.0);
                [at[0] + s * (q[0] - at[0]), at[1] + s * (q[1] - at[1])]
            });
        let (a, b) = (view.px(from[0], from[1]), view.px(at[0], at[1]));
        if rgb.iter().all(|&c| c <= 0.0) {
            continue;
        }
        let mut hit = img.splat(a, b, sigma, rgb);
        if p.glow > 0.0 {
            hit |= img.splat(a, b, sigma * p.glow_radius, rgb.map(|c| c * p.glow));
        }
        if hit {
            drawn.drawn += 1;
            let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            if l > sigma {
                drawn.streaks += 1;
            }
        } else {
            drawn.culled += 1;
        }
    }
    (img, drawn)
}

/// For each particle of `now`, its position in `prev` (ids are increasing in both).
fn previous_positions(now: &Particles, prev: Option<&Particles>) -> Vec<Option<[f64; 2]>> {
    let mut out = vec![None; now.len()];
    let Some(prev) = prev else { return out };
    let ppos = prev.column(Attribute::Position).expect("always stored");
    let pids = prev.ids();
    let mut j = 0;
    for (i, id) in now.ids().iter().enumerate() {
        while j < pids.len() && pids[j] < *id {
            j += 1;
        }
        if j < pids.len() && pids[j] == *id {
            out[i] = Some([ppos[3 * j], ppos[3 * j + 1]]);
        }
    }
    out
}

/// Encode 8-bit sRGB pixels as a PNG (deterministic bytes), compressed hard (for committed
/// figures).
pub fn png_bytes(width: u32, height: u32, srgb8: &[u8]) -> Result<Vec<u8>, String> {
    encode_png(width, height, srgb8, png::Compression::Best)
}

fn encode_png(
    width: u32,
    height: u32,
    srgb8: &[u8],
    compression: png::Compression,
) -> Result<Vec<u8>, String> {
    let mut buf = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut buf, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(compression);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(srgb8).map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

/// Standard base64 (RFC 4648, with padding).
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// One frame as PNG bytes (see [`render`]; default compression, for speed).
pub fn png_frame(
    now: &Particles,
    prev: Option<&Particles>,
    colliders: &[Collider],
    p: &RenderParams,
) -> Result<Vec<u8>, String> {
    let (img, _) = render(now, prev, colliders, p);
    encode_png(
        img.width,
        img.height,
        &img.to_srgb8(),
        png::Compression::Default,
    )
}

/// One frame as an SVG document holding the rendered PNG (SVG itself cannot add light in linear
/// space and tone map it).
pub fn svg_frame(
    now: &Particles,
    prev: Option<&Particles>,
    colliders: &[Collider],
    p: &RenderParams,
) -> Result<String, String> {
    let png = png_frame(now, prev, colliders, p)?;
    let (w, h) = (p.width, p.height);
    Ok(format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n<image width=\"{w}\" height=\"{h}\" xlink:href=\"data:image/png;base64,{}\"/>\n</svg>\n",
        base64(&png)
    ))
}

/// All frames as one looping animated GIF, `delay_ms` per frame (colours quantised per frame).
pub fn gif_bytes(
    frames: &[Particles],
    colliders: &[Collider],
    p: &RenderParams,
    delay_ms: u32,
) -> Result<Vec<u8>, String> {
    let (w, h) = (
        u16::try_from(p.width).map_err(|_| "GIF frames are at most 65535 px wide")?,
        u16::try_from(p.height).map_err(|_| "GIF frames are at most 65535 px high")?,
    );
    let mut buf = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut buf, w, h, &[]).map_err(|e| e.to_string())?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| e.to_string())?;
        for (k, f) in frames.iter().enumerate() {
            let prev = k.checked_sub(1).map(|j| &frames[j]);
            let (img, _) = render(f, prev, colliders, p);
            let mut frame = gif::Frame::from_rgb_speed(w, h, &img.to_srgb8(), 10);
            frame.delay = (delay_ms / 10).clamp(1, u32::from(u16::MAX)) as u16;
            enc.write_frame(&frame).map_err(|e| e.to_string())?;
        }
    }
    Ok(buf)
}

/// A hero image: a shipped scene, the frame shown, and an optional second scheme whose run of
/// the same scene is drawn to the right of the scene's own (a comparison).
#[derive(Debug, Clone, Copy)]
pub struct Hero {
    /// The scene's file stem in `scenes/`.
    pub name: &'static str,
    /// The scene file's text.
    pub source: &'static str,
    /// The frame shown (1-based).
    pub frame: u32,
    /// A scheme spec run beside the scene's own.
    pub beside: Option<&'static str>,
}

/// The scenes shipped in `scenes/` and their hero images in `figures/`.
pub const HERO_SCENES: &[Hero] = &[
    Hero {
        name: "campfire",
        source: include_str!("../../scenes/campfire.toml"),
        frame: 96,
        beside: None,
    },
    Hero {
        name: "fountain",
        source: include_str!("../../scenes/fountain.toml"),
        frame: 90,
        beside: None,
    },
    Hero {
        name: "rain",
        source: include_str!("../../scenes/rain.toml"),
        frame: 48,
        beside: None,
    },
    Hero {
        name: "snow",
        source: include_str!("../../scenes/snow.toml"),
        frame: 96,
        beside: None,
    },
    Hero {
        name: "smoke",
        source: include_str!("../../scenes/smoke.toml"),
        frame: 120,
        beside: None,
    },
    Hero {
        name: "stiff-drag",
        source: include_str!("../../scenes/stiff-drag.toml"),
        frame: 24,
        beside: Some("backward-euler"),
    },
];

/// The file name of a scene's hero image in `figures/`.
pub fn hero_name(scene: &str) -> String {
    format!("scene-{scene}.png")
}

/// Run a shipped scene (its seed; its scheme, or `scheme`) to `frame` and render that frame
/// (streaks from frame − 1); returns the image and what was drawn.
pub fn scene_render(
    source: &str,
    name: &str,
    frame: u32,
    scheme: Option<&str>,
) -> Result<(Image, Drawn), String> {
    let path = format!("scenes/{name}.toml");
    let scene = super::Scene::parse(source, &path).map_err(|e| e.to_string())?;
    let scheme = scheme
        .map(str::parse::<super::WorldScheme>)
        .transpose()
        .map_err(|e| format!("{path}: {e}"))?;
    let (mut world, _) = scene
        .build(None, scheme)
        .map_err(|e| format!("{path}: {e}"))?;
    let mut prev = None;
    for k in 0..frame {
        if k + 1 == frame {
            prev = Some(world.snapshot());
        }
        world.step_frame().map_err(|e| format!("{path}: {e}"))?;
    }
    let params = scene.render.params(world.frame_dt());
    Ok(render(
        &world.particles,
        prev.as_ref(),
        &world.colliders,
        &params,
    ))
}

/// Place images side by side (equal heights), separated by a 2 px grey rule.
pub fn beside(images: &[Image]) -> Image {
    let h = images.iter().map(|i| i.height).max().unwrap_or(0);
    let rule = 2;
    let w =
        images.iter().map(|i| i.width).sum::<u32>() + rule * images.len().saturating_sub(1) as u32;
    let mut out = Image::filled(w, h, [0.05; 3]);
    let mut x0 = 0usize;
    for img in images {
        for j in 0..img.height as usize {
            let src = &img.light[j * img.width as usize..(j + 1) * img.width as usize];
            let at = j * w as usize + x0;
            out.light[at..at + src.len()].copy_from_slice(src);
        }
        x0 += (img.width + rule) as usize;
    }
    out
}

/// A hero image in linear light.
pub fn hero_render(hero: &Hero) -> Result<Image, String> {
    let (own, _) = scene_render(hero.source, hero.name, hero.frame, None)?;
    Ok(match hero.beside {
        None => own,
        Some(s) => beside(&[
            own,
            scene_render(hero.source, hero.name, hero.frame, Some(s))?.0,
        ]),
    })
}

/// Every hero image, `(file name, PNG bytes)` in [`HERO_SCENES`] order (scenes in parallel).
pub fn hero_images() -> Result<Vec<(String, Vec<u8>)>, String> {
    use rayon::prelude::*;
    HERO_SCENES
        .par_iter()
        .map(|hero| {
            let img = hero_render(hero)?;
            Ok((
                hero_name(hero.name),
                png_bytes(img.width, img.height, &img.to_srgb8())?,
            ))
        })
        .collect()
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
        // Over-exposed (2500 K is ~10³ × brighter than the 1000 K white point): white.
        let hot = blackbody_srgb(2500.0, 1000.0, 1.0);
        assert!(hot.iter().all(|&c| c >= 250), "{hot:?}");
        // Exposed to mid luminance, the hues: 2500 K yellow-orange, 1000 K red.
        let hue_hot = blackbody_srgb(2500.0, 2500.0, 0.5);
        let hue_cool = blackbody_srgb(1000.0, 1000.0, 0.5);
        assert!(
            hue_hot[0] >= hue_hot[1] && hue_hot[1] > hue_hot[2],
            "{hue_hot:?}"
        );
        assert!(
            u32::from(hue_cool[0]) > 2 * u32::from(hue_cool[1]) && hue_cool[1] >= hue_cool[2],
            "{hue_cool:?}"
        );
        // At one exposure a cooler blackbody is dimmer.
        let sum = |c: [u8; 3]| u32::from(c[0]) + u32::from(c[1]) + u32::from(c[2]);
        assert!(
            sum(blackbody_srgb(1500.0, 1500.0, 0.5)) > sum(blackbody_srgb(1200.0, 1500.0, 0.5))
        );
        assert!(
            sum(blackbody_srgb(1200.0, 1500.0, 0.5)) > sum(blackbody_srgb(1000.0, 1500.0, 0.5))
        );
        // Near D65 a blackbody looks neutral: 6500 K has nearly equal linear channels.
        let [r, g, b] = xyz_to_linear_srgb(blackbody_xyz(6500.0));
        assert!(
            (r / g - 1.0).abs() < 0.08 && (b / g - 1.0).abs() < 0.08,
            "{r} {g} {b}"
        );
    }

    #[test]
    fn tone_map_is_the_identity_below_the_knee_and_smooth_above() {
        for x in [0.0, 0.1, 0.5, KNEE] {
            assert_eq!(tone_map(x).to_bits(), x.to_bits());
        }
        let h = 1e-6;
        let slope = (tone_map(KNEE + h) - tone_map(KNEE)) / h;
        assert!((slope - 1.0).abs() < 1e-4, "C¹ at the knee: {slope}");
        let mut last = tone_map(KNEE);
        for k in 1..30 {
            let v = tone_map(KNEE + f64::from(k) * 0.1);
            assert!(v > last && v < 1.0);
            last = v;
        }
        assert_eq!(tone_map(f64::INFINITY).to_bits(), 1f64.to_bits());
        assert_eq!(tone_map(f64::NAN).to_bits(), 0f64.to_bits());
        // A single particle of a plain colour keeps exactly that colour; an over-exposed orange
        // runs to near white.
        assert_eq!(display([0.5, 0.2, 0.05]), [188, 124, 63]);
        let o = display([40.0, 12.0, 1.0]);
        assert!(o.iter().all(|&c| c >= 250), "{o:?}");
    }

    #[test]
    fn over_life_interpolates_evenly_spaced_keys() {
        let k = [[0.0], [1.0], [3.0]];
        assert_eq!(over_life(&k, 0.0), Some([0.0]));
        assert_eq!(over_life(&k, 0.25), Some([0.5]));
        assert_eq!(over_life(&k, 0.75), Some([2.0]));
        assert_eq!(over_life(&k, 1.0), Some([3.0]));
        assert_eq!(over_life(&k, 7.0), Some([3.0]));
        assert_eq!(over_life::<1>(&[], 0.5), None);
        assert_eq!(over_life(&[[4.0]], 0.5), Some([4.0]));
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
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
