//! Cumulative error curves as a standalone SVG (no plotting dependency: the figure is a few
//! dozen lines of markup).

use crate::Curve;

const PALETTE: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Draws `curves` (label, curve) on one plot: x = normalized geodesic error, y = % of points.
/// All curves should share the x range; the plot spans the largest threshold of any curve.
pub fn curves(title: &str, curves: &[(String, &Curve)]) -> String {
    let (w, h) = (640.0, 440.0);
    let (l, r, t, b) = (70.0, 170.0, 40.0, 60.0);
    let pw = w - l - r;
    let ph = h - t - b;
    let xmax = curves
        .iter()
        .filter_map(|(_, c)| c.thresholds.last().copied())
        .fold(0.0f64, f64::max)
        .max(1e-12);
    let px = |x: f64| l + pw * x / xmax;
    let py = |y: f64| t + ph * (1.0 - y);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        l + pw / 2.0,
        esc(title)
    );
    for i in 0..=5 {
        let y = i as f64 / 5.0;
        s.push_str(&format!(
            "<line x1=\"{l}\" y1=\"{0:.1}\" x2=\"{1:.1}\" y2=\"{0:.1}\" stroke=\"#ddd\"/><text x=\"{2}\" y=\"{3:.1}\" text-anchor=\"end\">{4}</text>\n",
            py(y),
            l + pw,
            l - 6.0,
            py(y) + 4.0,
            (y * 100.0).round()
        ));
    }
    for i in 0..=5 {
        let x = xmax * i as f64 / 5.0;
        s.push_str(&format!(
            "<line x1=\"{0:.1}\" y1=\"{t}\" x2=\"{0:.1}\" y2=\"{1:.1}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{2:.1}\" text-anchor=\"middle\">{3}</text>\n",
            px(x),
            t + ph,
            t + ph + 16.0,
            format!("{x:.3}").trim_end_matches('0').trim_end_matches('.')
        ));
    }
    s.push_str(&format!(
        "<rect x=\"{l}\" y=\"{t}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"black\"/>\n<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">geodesic error / √area</text>\n<text x=\"18\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {})\">% of points</text>\n",
        l + pw / 2.0,
        h - 18.0,
        t + ph / 2.0,
        t + ph / 2.0
    ));
    for (i, (label, c)) in curves.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<String> = c
            .thresholds
            .iter()
            .zip(&c.fraction)
            .map(|(&x, &y)| format!("{:.1},{:.1}", px(x), py(y)))
            .collect();
        s.push_str(&format!(
            "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"2\" points=\"{}\"/>\n",
            pts.join(" ")
        ));
        let ly = t + 14.0 + 20.0 * i as f64;
        s.push_str(&format!(
            "<line x1=\"{0}\" y1=\"{1:.1}\" x2=\"{2}\" y2=\"{1:.1}\" stroke=\"{color}\" stroke-width=\"3\"/><text x=\"{3}\" y=\"{4:.1}\">{5}</text>\n",
            l + pw + 12.0,
            ly,
            l + pw + 32.0,
            l + pw + 38.0,
            ly + 4.0,
            esc(label)
        ));
    }
    s.push_str("</svg>\n");
    s
}
