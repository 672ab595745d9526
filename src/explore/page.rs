//! The explorer as web pages: one self-contained HTML file (`stability-plot explore`), and the
//! files the book embeds (`book/src/explorer/`). The page script and style sheet live next to
//! this file (`explorer.js`, `explorer.css`) and are inlined or copied verbatim: no network, no
//! framework.

use super::{ExplorerData, data_json};
use crate::error::Error;

/// The page script: draws the regions from the data, evaluates `P/Q` at the reader's point.
pub const SCRIPT: &str = include_str!("explorer.js");

/// The page style sheet.
pub const STYLE: &str = include_str!("explorer.css");

/// Where a widget is placed and how it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Widget {
    /// Scheme ids shown at first (`modified-euler` is the α family).
    pub schemes: Vec<&'static str>,
    /// The starting z = λΔt.
    pub z: (f64, f64),
    /// A scene id: the widget shows its eigenvalues λΔt, and Δt is what moves.
    pub scene: Option<&'static str>,
}

impl Widget {
    /// The widget's placeholder element; the script fills it in.
    pub fn element(&self) -> String {
        let scene = self
            .scene
            .map(|s| format!(r#" data-scene="{s}""#))
            .unwrap_or_default();
        format!(
            r#"<div class="stepwise-explorer" data-schemes="{}" data-z="{},{}"{scene}><noscript>The interactive explorer needs JavaScript; the figures show the same regions.</noscript></div>"#,
            self.schemes.join(","),
            self.z.0,
            self.z.1
        )
    }
}

/// The chapters that embed the explorer: (file stem in `book/src/explorer/`, widget).
pub fn book_widgets() -> Vec<(&'static str, Widget)> {
    vec![
        (
            "stability-region",
            Widget {
                schemes: vec!["forward-euler", "backward-euler"],
                z: (-1.5, 0.8),
                scene: None,
            },
        ),
        (
            "runge-kutta",
            Widget {
                schemes: vec!["forward-euler", "modified-euler", "rk3", "rk4"],
                z: (-0.5, 1.5),
                scene: None,
            },
        ),
        (
            "particle-scenes",
            Widget {
                schemes: vec!["forward-euler", "backward-euler", "trapezoid"],
                z: (-4.0, 0.0),
                scene: Some("stiff-drag"),
            },
        ),
    ]
}

/// The data as a script that sets `window.STEPWISE_EXPLORER`.
pub fn data_script(data: &ExplorerData) -> Result<String, Error> {
    Ok(format!(
        "window.STEPWISE_EXPLORER = {};\n",
        data_json(data)?
    ))
}

/// The standalone page: data, script and style inline.
pub fn standalone_html(data: &ExplorerData) -> Result<String, Error> {
    let widget = Widget {
        schemes: vec!["forward-euler", "modified-euler", "rk4", "backward-euler"],
        z: (-1.5, 0.8),
        scene: None,
    };
    Ok(format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>stepwise: stability explorer</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1100px; padding: 1em 1.5em; color: #222; background: #fafafa; }}
h1 {{ font-size: 1.5em; margin: 0.3em 0; }}
p.lead {{ margin: 0.3em 0 1em; max-width: 60em; }}
{STYLE}</style>
</head>
<body>
<main>
<h1>Stability explorer</h1>
<p class="lead">One step of a Runge–Kutta scheme multiplies x by R(z), z = λΔt. Pick schemes, drag the
point z (or focus the plot and use the arrow keys; Shift for small steps), set λ and Δt separately, and
move modified Euler's α. The shaded regions are |R(z)| ≤ 1 with their exact boundaries, computed by
<code>stepwise</code>; the right plot is x<sub>n</sub> = R(z)<sup>n</sup> x<sub>0</sub>.</p>
{}
</main>
<script>
{}</script>
<script>
{}</script>
</body>
</html>
"#,
        widget.element(),
        data_script(data)?,
        SCRIPT
    ))
}

/// The book's files, as (file name, contents): the data, script and style, and one HTML snippet
/// per chapter (`{{{{#include explorer/<chapter>.html}}}}`).
pub fn book_files(data: &ExplorerData) -> Result<Vec<(String, String)>, Error> {
    let mut files = vec![
        ("data.js".to_string(), data_script(data)?),
        ("explorer.js".to_string(), SCRIPT.to_string()),
        ("explorer.css".to_string(), STYLE.to_string()),
    ];
    for (chapter, widget) in book_widgets() {
        files.push((
            format!("{chapter}.html"),
            format!(
                "<link rel=\"stylesheet\" href=\"explorer/explorer.css\">\n{}\n<script src=\"explorer/data.js\"></script>\n<script src=\"explorer/explorer.js\"></script>\n",
                widget.element()
            ),
        ));
    }
    Ok(files)
}
