//! `stability-plot region`: stability regions of any schemes, drawn or as JSON polylines.

use super::{Failure, print_json, resolve_schemes};
use crate::cli::RegionArgs;
use serde::Serialize;
use stepwise::analysis::region::Bounds;
use stepwise::plot::region::{
    RegionLayer, monotonicity_figure, monotonicity_overlay_figure, overlay_figure_of_layers,
    overlay_layers,
};
use stepwise::scheme::Scheme;

/// Replace a layer's region by the one measured from the stepper, in the same box. A step that
/// fails (Newton diverging next to a pole of R) counts as unstable there.
fn measure_layer(
    scheme: &Scheme,
    layer: &mut RegionLayer,
    resolution: usize,
    per_evaluation: bool,
) {
    let k = if per_evaluation {
        scheme.evaluations_per_step() as f64
    } else {
        1.0
    };
    let amp = |w: num_complex::Complex64| {
        stepwise::integrate::measured_amplification(scheme, w * k)
            .ok()
            .filter(|m| m.re.is_finite() && m.im.is_finite())
            .unwrap_or(num_complex::Complex64::new(1e100, 0.0))
    };
    layer.region =
        stepwise::analysis::region::stability_region(amp, layer.region.bounds, resolution);
    layer
        .details
        .push("measured: one real 2×2 step per grid point".to_string());
}

/// The finest grid `--measured` steps on (one real step per node: 10⁶ steps).
pub const MAX_MEASURED_RESOLUTION: usize = 1000;

/// A range whose width `MAX − MIN` overflows (`-1e308,1e308`) cannot be drawn or gridded.
fn finite_width(what: &str, (lo, hi): (f64, f64)) -> Result<(f64, f64), Failure> {
    if lo.is_finite() && hi.is_finite() && !(hi - lo).is_finite() {
        return Err(Failure::Usage(format!(
            "{what}: the width of {lo:e},{hi:e} overflows; give a range narrower than 1e308"
        )));
    }
    Ok((lo, hi))
}

#[derive(Serialize)]
struct BoundaryJson {
    id: String,
    boundary: Vec<Vec<[f64; 2]>>,
}

pub fn run(args: RegionArgs) -> Result<(), Failure> {
    let resolution = stepwise::analysis::region::check_resolution(args.resolution)?;
    let schemes = resolve_schemes(&args.schemes, false)?;
    if schemes.is_empty() {
        return Err(Failure::Usage(
            "region: give at least one --scheme ID or --tableau FILE".into(),
        ));
    }
    let parse = |what: &str, s: &Option<String>| {
        s.as_deref()
            .map(|s| Bounds::parse_range(what, s))
            .transpose()
    };
    let re = parse("--re", &args.re)?
        .map(|r| finite_width("--re", r))
        .transpose()?;
    let im = parse("--im", &args.im)?
        .map(|r| finite_width("--im", r))
        .transpose()?;
    let bounds = match (re, im) {
        (None, None) => None,
        (Some(re), Some(im)) => Some(Bounds::new(re, im)?),
        (Some(re), None) => {
            let b = Bounds::new(re, (-1.0, 1.0))?;
            let h = 0.5 * b.width();
            Some(Bounds::new(re, (-h, h))?)
        }
        (None, Some(im)) => {
            let b = Bounds::new((-1.0, 1.0), im)?;
            let w = b.height();
            Some(Bounds::new((-w, 0.25 * w), im)?)
        }
    };
    if args.measured && resolution > MAX_MEASURED_RESOLUTION {
        return Err(Failure::Usage(format!(
            "region: --measured takes one real step per grid point; --resolution must be at most {MAX_MEASURED_RESOLUTION} with it, got {resolution}"
        )));
    }
    if args.measured && args.monotonicity {
        return Err(Failure::Usage(
            "region: --measured draws stability regions; it does not combine with --monotonicity"
                .into(),
        ));
    }
    let mut layers = overlay_layers(&schemes, bounds, resolution, args.per_evaluation);
    if args.measured {
        for (s, layer) in schemes.iter().zip(layers.iter_mut()) {
            measure_layer(s, layer, resolution, args.per_evaluation);
        }
    }
    if args.json {
        let out: Vec<BoundaryJson> = schemes
            .iter()
            .zip(&layers)
            .map(|(s, l)| BoundaryJson {
                id: s.id().to_string(),
                boundary: l.region.boundary_points(),
            })
            .collect();
        return print_json(&out);
    }
    let svg = if args.monotonicity {
        if schemes.len() == 1 {
            monotonicity_figure(&schemes[0])?
        } else {
            let x_range = bounds.map(|b| -b.re.0).filter(|x| *x > 0.0).unwrap_or(6.0);
            monotonicity_overlay_figure(
                "Monotonicity on the negative real axis",
                &schemes,
                x_range,
            )?
        }
    } else {
        let names: Vec<&str> = schemes.iter().map(|s| s.name()).collect();
        let measured = if args.measured { "Measured s" } else { "S" };
        let title = if args.per_evaluation {
            format!("{measured}tability per v-evaluation: {}", names.join(", "))
        } else {
            format!("{measured}tability regions: {}", names.join(", "))
        };
        overlay_figure_of_layers(&title, &layers, args.per_evaluation)?
    };
    stepwise::plot::write_atomic(&args.output, &svg)?;
    println!("wrote {}", args.output.display());
    Ok(())
}
