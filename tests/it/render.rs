//! Particle rendering: additive Gaussian sprites in linear light, blackbody colour, streaks,
//! culling, colliders, keys over life, and the hero images of the shipped scenes.

use std::path::Path;
use stepwise::particles::render::{
    self, HERO_SCENES, Image, RenderParams, display, hero_name, render, scene_render, srgb_decode,
};
use stepwise::particles::{Attribute, AttributeSet, Collider, Particles, Scene};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Particles with the given attributes, one per row of `rows` (position first, then the other
/// attributes in `Attribute::ALL` order).
fn particles(extra: &[Attribute], rows: &[Vec<f64>]) -> Particles {
    let mut set = AttributeSet::new().with(Attribute::Position);
    for &a in extra {
        set.insert(a);
    }
    let mut p = Particles::new(set);
    for r in rows {
        let mut k = 0;
        p.push(|a| {
            let v = r[k..k + a.width()].to_vec();
            k += a.width();
            v
        });
    }
    p
}

fn dot(x: f64, y: f64) -> Vec<f64> {
    vec![x, y, 0.0]
}

/// 100 × 100 px over [0, 1]²: 100 px per metre.
fn params() -> RenderParams {
    RenderParams {
        width: 100,
        height: 100,
        view: [0.0, 1.0, 0.0, 1.0],
        radius: 0.04, // σ = 2 px
        shutter: 0.5,
        ..RenderParams::default()
    }
}

fn sum(img: &Image) -> f64 {
    img.light.iter().map(|p| p[0] + p[1] + p[2]).sum()
}

fn at(img: &Image, i: usize, j: usize) -> [f64; 3] {
    img.light[j * img.width as usize + i]
}

#[test]
fn off_view_particles_are_culled_never_clamped_onto_the_border() {
    let p = params();
    // Beyond every edge by more than the sprite's reach (3σ = 6 px = 0.06 m), far away,
    // at 7e21 m (a diverged run) and non-finite.
    let rows = [
        dot(1.07, 0.5),
        dot(-0.07, 0.5),
        dot(0.5, 1.07),
        dot(0.5, -0.07),
        dot(3.0, 0.5),
        dot(7e21, -7e21),
        dot(f64::NAN, 0.5),
        dot(f64::INFINITY, 0.5),
    ];
    let (img, drawn) = render(&particles(&[], &rows), None, &[], &p);
    assert_eq!(drawn.drawn, 0);
    assert_eq!(drawn.culled, rows.len());
    assert!(img.light.iter().all(|&c| c == [0.0; 3]), "no pixel drawn");
    // A particle half a sprite past the right edge lights only the columns within its reach.
    let (img, drawn) = render(&particles(&[], &[dot(1.03, 0.5)]), None, &[], &p);
    assert_eq!(drawn.drawn, 1);
    for j in 0..100 {
        for i in 0..100 {
            let lit = at(&img, i, j)[0] > 0.0;
            let (x, y) = ((i as f64 + 0.5) / 100.0, 1.0 - (j as f64 + 0.5) / 100.0);
            let d = ((x - 1.03).powi(2) + (y - 0.5).powi(2)).sqrt();
            assert_eq!(lit, d <= 0.06, "pixel ({i}, {j}) at {d} m");
        }
    }
}

/// The fountain at frame 90 (the 183 drops past the right edge): every lit pixel lies
/// within the sprite reach of a drop's true, unclamped streak, so no bar forms on the border.
#[test]
fn fountain_frame_lights_only_pixels_near_real_drops() {
    let hero = HERO_SCENES.iter().find(|h| h.name == "fountain").unwrap();
    let scene = Scene::parse(hero.source, "fountain.toml").unwrap();
    let (mut w, _) = scene.build(None, None).unwrap();
    let mut prev = w.snapshot();
    for k in 0..90 {
        if k == 89 {
            prev = w.snapshot();
        }
        w.step_frame().unwrap();
    }
    let p = scene.render.params(w.frame_dt());
    let empty = Particles::new(w.particles.attributes());
    let (base, _) = render(&empty, None, &w.colliders, &p);
    let (img, drawn) = render(&w.particles, Some(&prev), &w.colliders, &p);
    let pos = w.particles.column(Attribute::Position).unwrap();
    let off_right = pos.chunks(3).filter(|q| q[0] > p.view[1] + 0.1).count();
    assert!(
        off_right > 50,
        "the frame has drops past the edge: {off_right}"
    );
    assert!(drawn.culled >= off_right, "{drawn:?}");
    // Pixel reach of each particle: 3σ around its whole streak (one frame of path at most).
    let (sx, sy) = (
        f64::from(p.width) / (p.view[1] - p.view[0]),
        f64::from(p.height) / (p.view[3] - p.view[2]),
    );
    let px = |x: f64, y: f64| [(x - p.view[0]) * sx, (p.view[3] - y) * sy];
    let prev_pos = prev.column(Attribute::Position).unwrap();
    let vel = w.particles.column(Attribute::Velocity).unwrap();
    let segs: Vec<([f64; 2], [f64; 2])> = (0..w.particles.len())
        .map(|i| {
            let id = w.particles.ids()[i];
            let from = match prev.ids().iter().position(|&j| j == id) {
                Some(j) => [prev_pos[3 * j], prev_pos[3 * j + 1]],
                None => [
                    pos[3 * i] - vel[3 * i] * p.frame_dt,
                    pos[3 * i + 1] - vel[3 * i + 1] * p.frame_dt,
                ],
            };
            (px(from[0], from[1]), px(pos[3 * i], pos[3 * i + 1]))
        })
        .collect();
    let reach = 3.0 * (0.5 * p.radius * sx).max(0.5) + 1.0;
    let mut lit = 0;
    for j in 0..p.height as usize {
        for i in 0..p.width as usize {
            let k = j * p.width as usize + i;
            if img.light[k] == base.light[k] {
                continue;
            }
            lit += 1;
            let q = [i as f64 + 0.5, j as f64 + 0.5];
            let near = segs
                .iter()
                .any(|(a, b)| dist_to_segment(q, *a, *b) <= reach);
            assert!(near, "pixel ({i}, {j}) lit far from every drop");
        }
    }
    assert!(lit > 500, "{lit}");
    // The right-most column is not a bar: few of its pixels are lit.
    let edge = (0..p.height as usize)
        .filter(|&j| {
            let k = j * p.width as usize + p.width as usize - 1;
            img.light[k] != base.light[k]
        })
        .count();
    assert!(edge < p.height as usize / 4, "{edge} lit on the right edge");
}

fn dist_to_segment(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        (((q[0] - a[0]) * d[0] + (q[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((q[0] - a[0] - t * d[0]).powi(2) + (q[1] - a[1] - t * d[1]).powi(2)).sqrt()
}

#[test]
fn sprites_are_gaussian_and_add_in_linear_light() {
    let p = params();
    // A particle at a pixel centre (50.5, 49.5 px): light falls off as exp(−d²/2σ²), σ = 2 px.
    let (x, y) = (0.505, 1.0 - 0.495);
    let (one, _) = render(&particles(&[], &[dot(x, y)]), None, &[], &p);
    let peak = at(&one, 50, 49)[1];
    assert!((peak - 1.0).abs() < 1e-12, "white at the centre: {peak}");
    for d in 1..6 {
        let v = at(&one, 50 + d, 49)[1];
        let want = (-(d as f64).powi(2) / 8.0).exp();
        assert!((v - want).abs() < 1e-12, "{d} px: {v} vs {want}");
    }
    assert_eq!(at(&one, 57, 49), [0.0; 3], "nothing beyond 3σ");
    // Additive: two particles give exactly the sum of their separate images.
    let (two, _) = render(
        &particles(&[], &[dot(x, y), dot(x + 0.03, y)]),
        None,
        &[],
        &p,
    );
    let (other, _) = render(&particles(&[], &[dot(x + 0.03, y)]), None, &[], &p);
    for k in 0..two.light.len() {
        for c in 0..3 {
            let s = one.light[k][c] + other.light[k][c];
            assert!((two.light[k][c] - s).abs() < 1e-12);
        }
    }
    // Where they overlap the summed light exceeds either alone and is tone mapped, not clipped.
    assert!(at(&two, 52, 49)[1] > 1.0);
    assert!(display(at(&two, 52, 49))[1] == 255);
    assert!(display([0.5; 3])[0] == (render::srgb_encode(0.5) * 255.0).round() as u8);
}

#[test]
fn fast_particles_streak_along_their_path_with_the_light_of_a_dot() {
    let p = params();
    let still = particles(&[], &[dot(0.5, 0.5)]);
    // The same particle, 0.4 m to the left one frame earlier: with shutter 0.5 it streaks over
    // the last 0.2 m = 20 px.
    let before = particles(&[], &[dot(0.1, 0.5)]);
    let (dot_img, d0) = render(&still, None, &[], &p);
    let (streak, d1) = render(&still, Some(&before), &[], &p);
    assert_eq!((d0.streaks, d1.streaks), (0, 1));
    let row = 49;
    let lit = |img: &Image| {
        (0..100)
            .filter(|&i| at(img, i, row)[1] > 0.01)
            .collect::<Vec<_>>()
    };
    let (a, b) = (lit(&dot_img), lit(&streak));
    let width = |v: &[usize]| v.last().unwrap() - v.first().unwrap();
    assert!(
        width(&b) >= width(&a) + 18 && width(&b) <= width(&a) + 22,
        "{a:?} {b:?}"
    );
    // It extends backwards (to the left) from the particle, not ahead of it (its light is
    // spread, so its faint rim may end a pixel short).
    let (ea, eb) = (*a.last().unwrap(), *b.last().unwrap());
    assert!(eb <= ea && eb + 1 >= ea, "{a:?} {b:?}");
    // The blur spreads the dot's light, it does not add any: the totals agree to 2%.
    assert!((sum(&streak) / sum(&dot_img) - 1.0).abs() < 0.02);
    // Shutter 0: a dot again.
    let (closed, _) = render(
        &still,
        Some(&before),
        &[],
        &RenderParams {
            shutter: 0.0,
            ..p.clone()
        },
    );
    assert_eq!(closed, dot_img);
    // A particle born during the frame (not in the previous one) streaks along its velocity.
    let born = particles(
        &[Attribute::Velocity],
        &[vec![0.5, 0.5, 0.0, 9.6, 0.0, 0.0]],
    );
    let (v_img, dv) = render(&born, Some(&particles(&[], &[])), &[], &p);
    assert_eq!(dv.streaks, 1);
    // 9.6 m/s × 1/24 s × 0.5 = 0.2 m, as above.
    assert_eq!(lit(&v_img), b);
}

#[test]
fn keys_over_life_change_size_alpha_and_colour() {
    let life = [Attribute::Age, Attribute::Lifetime];
    // (age, lifetime) = (0, 2), (2, 2): start and end of life.
    let young = particles(&life, &[vec![0.5, 0.5, 0.0, 0.0, 2.0]]);
    let old = particles(&life, &[vec![0.5, 0.5, 0.0, 2.0, 2.0]]);
    let p = RenderParams {
        size_over_life: vec![1.0, 3.0],
        alpha_over_life: vec![1.0, 0.25],
        color_over_life: vec![[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        ..params()
    };
    let (y, _) = render(&young, None, &[], &p);
    let (o, _) = render(&old, None, &[], &p);
    // Young: red, peak 1. Old: blue, peak 0.25, σ three times wider (light ∝ σ²·alpha).
    assert!(at(&y, 50, 50)[0] > 0.8 && at(&y, 50, 50)[2] == 0.0);
    assert!(at(&o, 50, 50)[2] > 0.2 && at(&o, 50, 50)[0] == 0.0);
    let ratio = sum(&o) / sum(&y);
    assert!((ratio - 9.0 * 0.25).abs() < 0.05, "{ratio}");
    // Half-way: the linear interpolation of the keys.
    let mid = particles(&life, &[vec![0.5, 0.5, 0.0, 1.0, 2.0]]);
    let (m, _) = render(&mid, None, &[], &p);
    let c = at(&m, 50, 50);
    assert!(c[0] > 0.0 && (c[0] - c[2]).abs() < 1e-3 * c[0], "{c:?}");
    // Alpha 0 at the end of life: nothing drawn.
    let gone = RenderParams {
        alpha_over_life: vec![1.0, 0.0],
        ..p
    };
    let (g, _) = render(&old, None, &[], &gone);
    assert_eq!(sum(&g), 0.0);
}

#[test]
fn background_and_colliders_are_drawn_visibly() {
    let p = RenderParams {
        background: [0.1, 0.2, 0.3],
        ..params()
    };
    let empty = particles(&[], &[]);
    let (img, _) = render(&empty, None, &[], &p);
    let px = display(img.light[0]);
    assert_eq!(px, [26, 51, 77], "sRGB 0.1, 0.2, 0.3 round-trips");
    assert!(img.light.iter().all(|&c| c == img.light[0]));
    let colliders = [
        Collider::Ground {
            height: 0.2,
            restitution: 0.5,
            friction: 0.1,
        },
        Collider::Sphere {
            center: [0.5, 0.6, 0.0],
            radius: 0.2,
            restitution: 0.5,
            friction: 0.1,
        },
    ];
    let black = params();
    let (img, _) = render(&empty, None, &colliders, &black);
    let srgb = |i, j| display(at(&img, i, j));
    let bright = |c: [u8; 3]| c.iter().map(|&v| u32::from(v)).sum::<u32>() / 3;
    // Inside the sphere (lit side and centre) and the ground band: clearly visible on black.
    assert!(bright(srgb(45, 35)) > 100, "{:?}", srgb(45, 35));
    assert!(bright(srgb(50, 40)) > 60, "{:?}", srgb(50, 40));
    assert!(bright(srgb(50, 90)) > 60, "{:?}", srgb(50, 90));
    // Outside both: background.
    assert_eq!(srgb(5, 10), [0, 0, 0]);
    assert_eq!(srgb(95, 70), [0, 0, 0]);
}

/// The campfire hero frame: the hottest spark's pixel is near white, the coolest spark's is red.
#[test]
fn hottest_spark_is_near_white_and_a_cooling_one_red() {
    let hero = HERO_SCENES.iter().find(|h| h.name == "campfire").unwrap();
    let scene = Scene::parse(hero.source, "campfire.toml").unwrap();
    let (mut w, _) = scene.build(None, None).unwrap();
    for _ in 0..hero.frame {
        w.step_frame().unwrap();
    }
    let p = scene.render.params(w.frame_dt());
    let (img, _) = render(&w.particles, None, &[], &p);
    let t = w.particles.column(Attribute::Temperature).unwrap();
    let pos = w.particles.column(Attribute::Position).unwrap();
    let pixel = |i: usize| {
        let x = ((pos[3 * i] - p.view[0]) / (p.view[1] - p.view[0]) * f64::from(p.width)) as usize;
        let y =
            ((p.view[3] - pos[3 * i + 1]) / (p.view[3] - p.view[2]) * f64::from(p.height)) as usize;
        display(img.light[y * p.width as usize + x])
    };
    let by_t = |a: &usize, b: &usize| t[*a].total_cmp(&t[*b]);
    let hottest = (0..t.len()).max_by(by_t).unwrap();
    let coolest = (0..t.len()).min_by(by_t).unwrap();
    let hot = pixel(hottest);
    assert!(t[hottest] > 1700.0, "{}", t[hottest]);
    assert!(hot.iter().all(|&c| c >= 235), "{} K: {hot:?}", t[hottest]);
    let cool = pixel(coolest);
    assert!(t[coolest] < 1000.0, "{}", t[coolest]);
    assert!(
        cool[0] > 100 && u32::from(cool[1]) * 2 < u32::from(cool[0]) && cool[2] < 40,
        "{} K: {cool:?}",
        t[coolest]
    );
    // The brightest pixel of the whole frame is near white too (not the old (255, 145, 33)).
    let brightest = img
        .to_srgb8()
        .chunks(3)
        .max_by_key(|c| c.iter().map(|&v| u32::from(v)).sum::<u32>())
        .map(|c| [c[0], c[1], c[2]])
        .unwrap();
    assert!(brightest.iter().all(|&c| c >= 235), "{brightest:?}");
}

/// The smoke scene is soft: no sharp edges (neighbouring pixels differ by little), yet visible.
#[test]
fn smoke_is_soft() {
    let hero = HERO_SCENES.iter().find(|h| h.name == "smoke").unwrap();
    let (img, drawn) = scene_render(hero.source, hero.name, hero.frame, None).unwrap();
    assert!(drawn.drawn > 100, "{drawn:?}");
    let srgb = img.to_srgb8();
    let w = img.width as usize;
    let bg = display(srgb_bg(hero.source));
    let (mut max_step, mut visible) = (0i32, 0);
    // Above the ground band only.
    for j in 0..(img.height as usize * 8 / 10) {
        for i in 0..w - 1 {
            let a = &srgb[3 * (j * w + i)..3 * (j * w + i) + 3];
            let b = &srgb[3 * (j * w + i + 1)..3 * (j * w + i + 1) + 3];
            for c in 0..3 {
                max_step = max_step.max((i32::from(a[c]) - i32::from(b[c])).abs());
            }
            if i32::from(a[1]) > i32::from(bg[1]) + 40 {
                visible += 1;
            }
        }
    }
    assert!(visible > 5000, "{visible} pixels of smoke");
    assert!(
        max_step <= 8,
        "an edge of {max_step} levels between neighbours"
    );
}

fn srgb_bg(src: &str) -> [f64; 3] {
    let s = Scene::parse(src, "s.toml").unwrap();
    s.render.params(1.0 / 24.0).background.map(srgb_decode)
}

#[test]
fn every_shipped_scene_has_a_deterministic_hero_image() {
    let mut stems: Vec<String> = std::fs::read_dir(root().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    stems.sort();
    let mut heroes: Vec<String> = HERO_SCENES.iter().map(|h| h.name.to_string()).collect();
    heroes.sort();
    assert_eq!(stems, heroes, "one hero per scenes/*.toml");
    for h in HERO_SCENES {
        let file = std::fs::read_to_string(root().join(format!("scenes/{}.toml", h.name))).unwrap();
        assert_eq!(file, h.source, "{}", h.name);
    }
    let a = render::hero_images().unwrap();
    let b = render::hero_images().unwrap();
    assert_eq!(a, b, "byte-identical run to run");
    for (name, png) in &a {
        assert_eq!(&png[1..4], b"PNG", "{name}");
        assert!(name.starts_with("scene-"));
    }
    assert_eq!(a[0].0, hero_name("campfire"));
    // The README shows every hero image.
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    for (name, _) in &a {
        assert!(
            readme.contains(&format!("figures/{name}")),
            "README shows {name}"
        );
    }
}

#[test]
fn stiff_drag_hero_sets_forward_euler_beside_backward_euler() {
    let hero = HERO_SCENES.iter().find(|h| h.name == "stiff-drag").unwrap();
    assert_eq!(hero.beside, Some("backward-euler"));
    let (fe, dfe) = scene_render(hero.source, hero.name, hero.frame, None).unwrap();
    let (be, dbe) = scene_render(hero.source, hero.name, hero.frame, hero.beside).unwrap();
    // Forward Euler has flung particles out of view; Backward Euler keeps every one in.
    assert!(dfe.culled >= 5, "{dfe:?}");
    assert_eq!(dbe.culled, 0, "{dbe:?}");
    assert_eq!(dbe.drawn, dfe.drawn + dfe.culled, "the same births");
    let both = render::beside(&[fe.clone(), be]);
    assert_eq!(both.width, 2 * fe.width + 2);
}

#[test]
fn frames_embed_the_rendered_png() {
    let p = params();
    let parts = particles(&[], &[dot(0.5, 0.5)]);
    let png = render::png_frame(&parts, None, &[], &p).unwrap();
    let svg = render::svg_frame(&parts, None, &[], &p).unwrap();
    assert!(svg.starts_with("<svg"));
    assert!(
        svg.contains("data:image/png;base64,iVBORw0KGgo"),
        "PNG signature in base64"
    );
    assert!(svg.len() > png.len() * 4 / 3);
    let gif = render::gif_bytes(&[parts.clone(), parts], &[], &p, 40).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
}

#[test]
fn render_keys_are_read_checked_and_listed() {
    let keys = [
        ("background", "[0.1, 0.1, 0.1]"),
        ("size_over_life", "[1, 2]"),
        ("alpha_over_life", "[1, 0.5, 0]"),
        ("color_over_life", "[[1, 0, 0], [0, 0, 1]]"),
        ("shutter", "0.25"),
        ("glow", "0.1"),
        ("glow_radius", "5"),
        ("collider_color", "[0.5, 0.5, 0.5]"),
        ("luminance_exponent", "0.5"),
    ];
    let listed = stepwise::particles::scene::EFFECTS
        .iter()
        .find(|e| e.0 == "[render]")
        .unwrap();
    for (k, v) in keys {
        let s = Scene::parse(&format!("[scene]\n[render]\n{k} = {v}\n"), "s.toml").unwrap();
        assert_ne!(
            s.render.params(0.1),
            Scene::parse("[scene]\n", "s.toml")
                .unwrap()
                .render
                .params(0.1),
            "{k} changes the parameters"
        );
        assert!(listed.1.contains(k), "--list-effects lists {k}");
        assert!(listed.2.contains(k), "--list-effects explains {k}");
    }
    for (k, v) in [
        ("size_over_life", "[]"),
        ("alpha_over_life", "[-1]"),
        ("color_over_life", "[[2, 0, 0]]"),
        ("shutter", "1.5"),
        ("luminance_exponent", "0"),
        ("glow", "-1"),
        ("background", "[0, 0]"),
        ("background", "[0, 0, 0, 0]"),
        ("collider_color", "[0.5, 0.5]"),
        ("color_over_life", "[[1, 0]]"),
        ("color_over_life", "[[1, 0, 0, 1]]"),
    ] {
        let e = Scene::parse(&format!("[scene]\n[render]\n{k} = {v}\n"), "s.toml").unwrap_err();
        assert!(e.to_string().contains(k), "{k} = {v}: {e}");
    }
}
