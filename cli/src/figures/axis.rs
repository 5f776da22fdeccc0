//! Axes and chart panels drawn as SVG with float coordinates: linear, logarithmic and symmetric-log
//! scales, each with at least three labelled ticks over any range, and a panel that sizes its
//! margins from its own tick labels, so that no label is clipped.

use std::fmt::Write as _;

use super::svg::{self, SMALL, text_width, tick_labels, xml};

/// How values map onto an axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// Evenly.
    Linear,
    /// By `log₁₀` (positive values only).
    Log,
    /// `sign(v) · log₁₀(1 + |v|/c)`: logarithmic in magnitude on both sides of zero, linear
    /// within `c` of it, so that a quantity spanning decades keeps its sign visible.
    SymLog {
        /// The linear threshold.
        c: f64,
    },
}

/// One axis: its range, scale and label.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The lower end of the range.
    pub lo: f64,
    /// The upper end.
    pub hi: f64,
    /// The scale.
    pub scale: Scale,
    /// The label, with units.
    pub label: String,
}

/// The finite values' (min, max), if any.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    (lo <= hi).then_some((lo, hi))
}

/// `v` held within ±`f64::MAX`: a range padded past the largest float (an `r_max` of 1.7e308
/// times 1.08) would otherwise end at infinity, which the ticks, the pixel mapping and the
/// report's script (through `data-y-hi`) cannot use.
fn within_f64(v: f64) -> f64 {
    v.clamp(-f64::MAX, f64::MAX)
}

impl Axis {
    /// A linear axis over `values`, padded by `pad` of the span (a constant gets a unit span).
    pub fn linear(values: impl Iterator<Item = f64>, pad: f64, label: &str) -> Axis {
        let (lo, hi) = extent(values).unwrap_or((0.0, 1.0));
        let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        let (lo, hi) = if hi > lo {
            (lo - pad * span, hi + pad * span)
        } else {
            (lo - 0.5 * span, hi + 0.5 * span)
        };
        Axis::range(lo, hi, label)
    }

    /// A linear axis over exactly `[lo, hi]`, each end held within ±`f64::MAX`.
    pub fn range(lo: f64, hi: f64, label: &str) -> Axis {
        Axis {
            lo: within_f64(lo),
            hi: within_f64(hi),
            scale: Scale::Linear,
            label: label.to_string(),
        }
    }

    /// For positive values over a decade or more: a log axis. Otherwise (under a decade, or any
    /// value ≤ 0), a linear one, whose ticks read better than one or two decade labels.
    pub fn positive(values: impl Iterator<Item = f64> + Clone, label: &str) -> Axis {
        match extent(values.clone()) {
            Some((lo, hi)) if lo > 0.0 && hi / lo >= 10.0 => Axis {
                lo: lo / 1.5,
                hi: within_f64(hi * 1.5),
                scale: Scale::Log,
                label: label.to_string(),
            },
            // A quantity that is never negative keeps its axis at or above zero (an L of 0
            // otherwise got an axis from −0.5).
            Some((0.0, 0.0)) => Axis::range(0.0, 1.0, label),
            Some((lo, _)) if lo >= 0.0 => {
                let axis = Axis::linear(values, 0.06, label);
                Axis::range(axis.lo.max(0.0), axis.hi, label)
            }
            _ => Axis::linear(values, 0.06, label),
        }
    }

    /// For a signed quantity whose magnitude spans decades: a symmetric-log axis that keeps zero
    /// in view, its threshold the decade of the smallest non-zero magnitude (at most 10⁻¹² of the
    /// largest). A magnitude within a decade gets a linear axis through zero.
    pub fn signed(values: impl Iterator<Item = f64> + Clone, label: &str) -> Axis {
        let magnitudes = values.clone().map(f64::abs).filter(|v| *v > 0.0);
        let Some((small, large)) = extent(magnitudes) else {
            return Axis::linear(values.chain([0.0]), 0.06, label);
        };
        if large / small < 10.0 {
            return Axis::linear(values.chain([0.0]), 0.06, label);
        }
        let c = 10f64.powf(small.max(large * 1e-12).log10().floor());
        let (lo, hi) = extent(values.chain([0.0])).unwrap_or((0.0, 0.0));
        let mut axis = Axis {
            lo,
            hi,
            scale: Scale::SymLog { c },
            label: label.to_string(),
        };
        // Pad by 4 % of the transformed span, then map back.
        let (f0, f1) = (axis.forward(lo), axis.forward(hi));
        let pad = 0.04 * (f1 - f0);
        axis.lo = within_f64(axis.backward(f0 - pad));
        axis.hi = within_f64(axis.backward(f1 + pad));
        axis
    }

    /// The scale's transform.
    fn forward(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => v,
            Scale::Log => v.log10(),
            Scale::SymLog { c } => v.signum() * (v.abs() / c).ln_1p() / std::f64::consts::LN_10,
        }
    }

    fn backward(&self, f: f64) -> f64 {
        match self.scale {
            Scale::Linear => f,
            Scale::Log => 10f64.powf(f),
            Scale::SymLog { c } => f.signum() * c * (10f64.powf(f.abs()) - 1.0),
        }
    }

    /// Where `v` lies between the ends, 0 at `lo` and 1 at `hi` (NaN for a log axis's v ≤ 0).
    pub fn fraction(&self, v: f64) -> f64 {
        let (f0, f1) = (self.forward(self.lo), self.forward(self.hi));
        (self.forward(v) - f0) / (f1 - f0)
    }

    /// The labelled ticks inside the range: at least three.
    pub fn ticks(&self) -> Vec<(f64, String)> {
        let inside =
            |v: &f64| *v >= self.lo - 1e-12 * self.lo.abs() && *v <= self.hi * (1.0 + 1e-12);
        match self.scale {
            Scale::Linear => labelled(linear_ticks(self.lo, self.hi)),
            Scale::Log => labelled(log_ticks(self.lo, self.hi)),
            Scale::SymLog { c } => {
                // ±c sits a third of a decade from 0, too close to label: decades start at 10c.
                let magnitudes = |bound: f64| {
                    if bound.abs() > 10.0 * c {
                        log_ticks(10.0 * c, bound.abs())
                    } else {
                        Vec::new()
                    }
                };
                let mut ticks: Vec<f64> = magnitudes(self.lo).iter().map(|v| -v).collect();
                ticks.push(0.0);
                ticks.extend(magnitudes(self.hi));
                if ticks.len() < 3 {
                    ticks.extend([-c, c]);
                }
                ticks.retain(inside);
                ticks.sort_by(f64::total_cmp);
                labelled(thin(ticks, 7))
            }
        }
    }
}

/// Ticks with their labels, in the one format of [`tick_labels`].
fn labelled(ticks: Vec<f64>) -> Vec<(f64, String)> {
    let labels = tick_labels(&ticks);
    ticks.into_iter().zip(labels).collect()
}

/// 1, 2 or 5 times a power of ten, at or above `raw`.
pub fn nice_step(raw: f64) -> f64 {
    let power = 10f64.powf(raw.log10().floor());
    let mantissa = raw / power;
    power
        * if mantissa <= 1.0 {
            1.0
        } else if mantissa <= 2.0 {
            2.0
        } else if mantissa <= 5.0 {
            5.0
        } else {
            10.0
        }
}

/// Multiples of a nice step inside `[lo, hi]`, three to about seven of them.
pub fn linear_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if span == f64::INFINITY && lo.is_finite() && hi.is_finite() {
        // Ends more than f64::MAX apart: the ticks of the half range, doubled (still multiples of
        // a nice step).
        return linear_ticks(0.5 * lo, 0.5 * hi)
            .into_iter()
            .map(|v| 2.0 * v)
            .collect();
    }
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    for parts in [5.0, 8.0, 12.0, 20.0] {
        let step = nice_step(span / parts);
        if !step.is_normal() {
            // A span of a few subnormals: its parts underflow, and a step of 0 has no multiples.
            break;
        }
        let first = (lo / step).ceil() as i64;
        let last = (hi / step).floor() as i64;
        if last - first >= 2 {
            return (first..=last)
                .map(|i| {
                    let v = i as f64 * step;
                    if v.abs() < 1e-9 * step { 0.0 } else { v }
                })
                .collect();
        }
    }
    let mut ends = vec![lo, 0.5 * (lo + hi), hi];
    ends.dedup();
    ends
}

/// Decades inside `[lo, hi]` (thinned to at most seven); with fewer than three, the 2 and 5 of
/// each decade too, then every integer multiple.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let at = |mantissas: &[f64]| -> Vec<f64> {
        (first..=last)
            .flat_map(|e| mantissas.iter().map(move |m| m * 10f64.powi(e)))
            .filter(|v| *v >= lo * (1.0 - 1e-12) && *v <= hi * (1.0 + 1e-12))
            .collect()
    };
    for mantissas in [
        &[1.0][..],
        &[1.0, 2.0, 5.0],
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    ] {
        let ticks = at(mantissas);
        if ticks.len() >= 3 {
            return thin(ticks, 7);
        }
    }
    at(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
}

/// Every k-th of `ticks` so that at most `most` remain (zero, when present, is kept).
fn thin(ticks: Vec<f64>, most: usize) -> Vec<f64> {
    if ticks.len() <= most {
        return ticks;
    }
    let stride = ticks.len().div_ceil(most);
    let anchor = ticks.iter().position(|v| *v == 0.0).unwrap_or(0);
    ticks
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i.abs_diff(anchor) % stride == 0)
        .map(|(_, v)| v)
        .collect()
}

/// Gives every panel the largest left and right margins among them, so that their time axes
/// line up.
pub fn align(panels: &mut [Panel]) {
    let left = panels
        .iter()
        .map(|p| p.plot.left)
        .fold(f64::NEG_INFINITY, f64::max);
    let right = panels
        .iter()
        .map(|p| p.plot.left + p.plot.width)
        .fold(f64::INFINITY, f64::min);
    for panel in panels {
        panel.plot.left = left;
        panel.plot.width = right - left;
    }
}

/// Where a marker's label sits: along the top or the bottom of the plot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    /// Below the top edge.
    Top,
    /// Above the bottom edge.
    Bottom,
}

/// A rectangle in SVG pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Left edge.
    pub left: f64,
    /// Top edge.
    pub top: f64,
    /// Width.
    pub width: f64,
    /// Height.
    pub height: f64,
}

/// The share of a panel's width (or height) that its two margins may take together: however wide
/// the tick labels, the plot keeps the rest, so that its size (and the scale of a figure sized from
/// it) stays positive.
const MARGINS_SHARE: f64 = 0.6;

/// The margins `(a, b)` on either side of a plot in a panel `extent` across, scaled down together
/// to at most [`MARGINS_SHARE`] of it (and to zero for an extent that is not a positive number).
fn margins(a: f64, b: f64, extent: f64) -> (f64, f64) {
    let room = if extent > 0.0 {
        MARGINS_SHARE * extent
    } else {
        0.0
    };
    let shrink = if a + b > room { room / (a + b) } else { 1.0 };
    (a * shrink, b * shrink)
}

/// A chart panel: two axes and the plotting rectangle between their labels.
#[derive(Clone, Debug)]
pub struct Panel {
    /// The horizontal axis.
    pub x: Axis,
    /// The vertical axis.
    pub y: Axis,
    /// The plotting area.
    pub plot: Rect,
    /// The whole panel, labels included.
    pub outer: Rect,
    /// A name for the SVG (`class` of its group, `id` of its clip path).
    pub name: String,
}

impl Panel {
    /// A panel filling `outer`, its margins sized to hold the tick labels and axis labels.
    pub fn new(name: &str, x: Axis, y: Axis, outer: Rect) -> Panel {
        let y_labels = y
            .ticks()
            .iter()
            .map(|(_, l)| text_width(l, SMALL))
            .fold(0.0, f64::max);
        let last_x = x.ticks().last().map_or(0.0, |(_, l)| text_width(l, SMALL));
        let (left, right) = margins(
            1.4 * SMALL + y_labels + 8.0,
            (0.5 * last_x).max(8.0) + 4.0,
            outer.width,
        );
        let (top, bottom) = margins(0.4 * SMALL, 2.9 * SMALL + 8.0, outer.height);
        Panel {
            x,
            y,
            plot: Rect {
                left: outer.left + left,
                top: outer.top + top,
                width: outer.width - left - right,
                height: outer.height - top - bottom,
            },
            outer,
            name: name.to_string(),
        }
    }

    /// The pixel column of `x`.
    pub fn px(&self, x: f64) -> f64 {
        self.plot.left + self.x.fraction(x) * self.plot.width
    }

    /// The pixel row of `y`.
    pub fn py(&self, y: f64) -> f64 {
        self.plot.top + (1.0 - self.y.fraction(y)) * self.plot.height
    }

    /// The frame, ticks, tick labels and axis labels, and the clip path of the plotting area.
    /// The group carries the mapping (`data-x-lo`, `data-x-hi`, `data-y-lo`, `data-y-hi`, and the
    /// plot's `data-left`, `data-top`, `data-width`, `data-height`) for the report's script, which
    /// uses it on linear axes.
    pub fn frame(&self, svg: &mut String) {
        let Rect {
            left,
            top,
            width,
            height,
        } = self.plot;
        let (bottom, name) = (top + height, &self.name);
        let _ = writeln!(
            svg,
            r##"<clipPath id="clip-{name}"><rect x="{left:.2}" y="{top:.2}" width="{width:.2}" height="{height:.2}"/></clipPath>
<g class="frame {name}" data-x-lo="{}" data-x-hi="{}" data-y-lo="{}" data-y-hi="{}" data-left="{left:.2}" data-width="{width:.2}" data-top="{top:.2}" data-height="{height:.2}">
<rect x="{left:.2}" y="{top:.2}" width="{width:.2}" height="{height:.2}" fill="none" stroke="#444" stroke-width="1"/>"##,
            self.x.lo, self.x.hi, self.y.lo, self.y.hi
        );
        let _ = writeln!(svg, r#"<g class="axis x">"#);
        for (v, label) in self.x.ticks() {
            let x = self.px(v);
            let _ = writeln!(
                svg,
                r##"<line x1="{x:.2}" y1="{bottom:.2}" x2="{x:.2}" y2="{:.2}" stroke="#444"/><text class="tick-label" x="{x:.2}" y="{:.2}" text-anchor="middle">{}</text>"##,
                bottom - 5.0,
                bottom + 1.1 * SMALL,
                xml(&label)
            );
        }
        let _ = writeln!(
            svg,
            r#"<text class="axis-label" x="{:.2}" y="{:.2}" text-anchor="middle">{}</text></g>"#,
            left + 0.5 * width,
            bottom + 2.5 * SMALL,
            xml(&self.x.label)
        );
        let _ = writeln!(svg, r#"<g class="axis y">"#);
        for (v, label) in self.y.ticks() {
            let y = self.py(v);
            let _ = writeln!(
                svg,
                r##"<line x1="{left:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="#444"/><text class="tick-label" x="{:.2}" y="{:.2}" text-anchor="end">{}</text>"##,
                left + 5.0,
                left - 5.0,
                y + 0.35 * SMALL,
                xml(&label)
            );
        }
        let (lx, ly) = (self.outer.left + SMALL, top + 0.5 * height);
        let _ = writeln!(
            svg,
            r#"<text class="axis-label" x="{lx:.2}" y="{ly:.2}" text-anchor="middle" transform="rotate(-90 {lx:.2} {ly:.2})">{}</text></g></g>"#,
            xml(&self.y.label)
        );
    }

    /// An upper bound of the bytes [`curve`](Self::curve) writes for `samples` points whose x
    /// never decreases (a time series): the polylines, and a ring for each narrow piece.
    pub fn curve_bytes_max(samples: f64) -> f64 {
        let points = svg::curve_points_max(samples) * svg::POINT_BYTES;
        let pieces = svg::curve_pieces_max(samples) * (2.0 * svg::ELEMENT_BYTES + svg::POINT_BYTES);
        svg::ELEMENT_BYTES + pieces + points
    }

    /// A curve through `points` (data coordinates), clipped to the plotting area, in pieces
    /// between missing values ([`svg::curve_pieces`]). A polyline less than a pixel wide shows
    /// little or nothing (a run that ends at t = 0, a value defined at one sample between
    /// gaps): a ring marks it.
    pub fn curve(
        &self,
        svg: &mut String,
        class: &str,
        points: impl Iterator<Item = (f64, f64)>,
        style: &str,
    ) {
        let pixels = points.map(|(x, y)| (self.px(x), self.py(y)));
        for piece in svg::curve_pieces(pixels) {
            let _ = writeln!(
                svg,
                r#"<polyline class="{class}" clip-path="url(#clip-{})" points="{}" fill="none" {style}/>"#,
                self.name,
                svg::points(piece.iter().copied())
            );
            let (first, last) = (piece[0], piece[piece.len() - 1]);
            if last.0 - first.0 < 1.0 {
                let (x, y) = first;
                let _ = writeln!(
                    svg,
                    r#"<circle class="{class} single-sample" cx="{x:.2}" cy="{y:.2}" r="4" fill="none" {style}/>"#
                );
            }
        }
    }

    /// Shaded spans of x, `(from, to, tooltip)`, over the plot's height and clipped to it; a
    /// pixel wide at least, so that a brief one shows, and moved inside the plot if it would
    /// start in its last pixel.
    pub fn spans(
        &self,
        svg: &mut String,
        class: &str,
        spans: impl Iterator<Item = (f64, f64, String)>,
        style: &str,
    ) {
        for (from, to, tooltip) in spans {
            let (x0, x1) = (self.px(from), self.px(to));
            if !(x0.is_finite() && x1.is_finite()) {
                continue;
            }
            let width = (x1 - x0).max(1.0);
            let x = x0.min(self.plot.left + self.plot.width - width);
            let _ = writeln!(
                svg,
                r#"<rect class="{class}" clip-path="url(#clip-{})" x="{x:.2}" y="{:.2}" width="{width:.2}" height="{:.2}" {style}><title>{}</title></rect>"#,
                self.name,
                self.plot.top,
                self.plot.height,
                xml(&tooltip)
            );
        }
    }

    /// A vertical marker at `x` with a label along `edge` (inside the plot, on the side with room).
    pub fn marker(&self, svg: &mut String, class: &str, x: f64, label: &str, edge: Edge) {
        self.markers(
            svg,
            class,
            &[(x, label.to_string(), label.to_string())],
            edge,
        );
    }

    /// Vertical markers at `(x, long, short)` with labels along `edge` that stay inside the plot
    /// and clear of each other: each label left of its line, else right of it, else slid inside;
    /// one that meets an earlier one goes a row further in. When the long labels need more than
    /// [`MARKER_ROWS`] rows the short ones are used, and a label with no free row is left out
    /// (its line stays), so labels never overlap nor run past the figure (the PNG cuts them).
    pub fn markers(
        &self,
        svg: &mut String,
        class: &str,
        marks: &[(f64, String, String)],
        edge: Edge,
    ) {
        let inside = |px: f64| {
            px.is_finite()
                && px >= self.plot.left - 0.5
                && px <= self.plot.left + self.plot.width + 0.5
        };
        let marks: Vec<(f64, &str, &str)> = (marks.iter())
            .map(|(x, long, short)| (self.px(*x), long.as_str(), short.as_str()))
            .filter(|m| inside(m.0))
            .collect();
        let rows = |short: bool, slide: bool| {
            let texts = marks
                .iter()
                .map(move |m| (m.0, if short { m.2 } else { m.1 }));
            self.marker_rows(texts.clone(), slide)
                .into_iter()
                .zip(texts.map(|m| m.1))
        };
        let all = |short, slide| rows(short, slide).all(|(spot, _)| spot.is_some());
        // Long labels beside their lines, else short ones, else short ones slid where needed.
        let (short, slide) = [(false, false), (true, false)]
            .into_iter()
            .find(|&(short, slide)| all(short, slide))
            .unwrap_or((true, true));
        let layout: Vec<_> = rows(short, slide).collect();
        for (&(px, ..), (spot, label)) in marks.iter().zip(layout) {
            self.marker_at(svg, class, px, spot.map(|s| (s, label)), edge);
        }
    }

    /// Per label `(pixel column, text)`, in order, its left edge and row, or None without room.
    /// A label that fits on neither side of its line is slid inside the plot if `slide`, else has
    /// no room.
    fn marker_rows<'a>(
        &self,
        marks: impl Iterator<Item = (f64, &'a str)>,
        slide: bool,
    ) -> Vec<Option<(f64, usize)>> {
        let (left, right) = (self.plot.left + 2.0, self.plot.left + self.plot.width - 2.0);
        let mut taken: Vec<(f64, f64, usize)> = Vec::new();
        let mut spots = Vec::new();
        for (px, label) in marks {
            let w = text_width(label, SMALL);
            let x = if px - 4.0 - w >= left {
                px - 4.0 - w
            } else if px + 4.0 + w <= right {
                px + 4.0
            } else {
                (px - 0.5 * w).clamp(left, (right - w).max(left))
            };
            let beside = px - 4.0 - w >= left || px + 4.0 + w <= right;
            let fits = w <= right - left && (slide || beside);
            let free = |row: usize| {
                (taken.iter()).all(|&(l, r, k)| k != row || x + w + 6.0 <= l || r + 6.0 <= x)
            };
            let spot = (0..MARKER_ROWS).find(|&row| fits && free(row));
            if let Some(row) = spot {
                taken.push((x, x + w, row));
            }
            spots.push(spot.map(|row| (x, row)));
        }
        spots
    }

    /// One marker line at pixel column `px`, with its label at `(left edge, row)` if any.
    fn marker_at(
        &self,
        svg: &mut String,
        class: &str,
        px: f64,
        label: Option<((f64, usize), &str)>,
        edge: Edge,
    ) {
        let colour = "#2a7d2a";
        let text = label.map_or_else(String::new, |((x, row), text)| {
            let step = 1.2 * SMALL * row as f64;
            let y = match edge {
                Edge::Top => self.plot.top + 1.1 * SMALL + step,
                Edge::Bottom => self.plot.top + self.plot.height - 0.5 * SMALL - step,
            };
            format!(
                r#"<text x="{x:.2}" y="{y:.2}" fill="{colour}" stroke="white" stroke-width="5" stroke-linejoin="round" paint-order="stroke" data-width="{:.2}">{}</text>"#,
                text_width(text, SMALL),
                xml(text)
            )
        });
        let _ = writeln!(
            svg,
            r#"<g class="{class}"><line x1="{px:.2}" y1="{:.2}" x2="{px:.2}" y2="{:.2}" stroke="{colour}" stroke-width="1.5" stroke-dasharray="6 4"/>{text}</g>"#,
            self.plot.top,
            self.plot.top + self.plot.height,
        );
    }
}

/// The most rows of marker labels along one edge of a plot.
const MARKER_ROWS: usize = 3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_range_has_three_ticks() {
        for (lo, hi) in [
            (0.0, 1.0),
            (0.0, 9026.1),
            (-0.013, 0.002),
            (3.2, 3.21),
            (1.0, 1.0 + 1e-9),
            (-5.0, 5.0),
        ] {
            let ticks = linear_ticks(lo, hi);
            assert!(
                ticks.len() >= 3 && ticks.len() <= 12,
                "{lo}..{hi}: {ticks:?}"
            );
            assert!(ticks.iter().all(|t| *t >= lo - 1e-12 && *t <= hi + 1e-12));
        }
        for (lo, hi) in [
            (1.0, 10.0),
            (0.5, 6.0),
            (1e-12, 1e3),
            (2.0, 25.0),
            (1e-30, 1e30),
        ] {
            let ticks = log_ticks(lo, hi);
            assert!(
                ticks.len() >= 3 && ticks.len() <= 9,
                "{lo}..{hi}: {ticks:?}"
            );
        }
    }

    /// A span of a few subnormals (a run of 5e-324 units of time) divides into parts of 0: the
    /// ticks are its ends, not the multiples of a zero step.
    #[test]
    fn a_subnormal_span_has_its_ends_as_ticks() {
        for (lo, hi) in [
            (0.0, 5e-324),
            (0.0, 2e-323),
            (1e-320, 1.5e-320),
            (-1e-310, 1e-310),
        ] {
            let ticks = linear_ticks(lo, hi);
            assert!(
                (2..=12).contains(&ticks.len()) && ticks.windows(2).all(|w| w[0] < w[1]),
                "{lo}..{hi}: {ticks:?}"
            );
            assert!(ticks.iter().all(|t| *t >= lo && *t <= hi));
        }
    }

    #[test]
    fn the_plot_keeps_a_share_of_the_panel_however_wide_the_margins() {
        assert_eq!(margins(40.0, 20.0, 520.0), (40.0, 20.0));
        let (left, right) = margins(1000.0, 250.0, 520.0);
        assert!((left + right - MARGINS_SHARE * 520.0).abs() < 1e-9);
        assert!((left / right - 4.0).abs() < 1e-9, "scaled together");
        assert_eq!(margins(40.0, 20.0, f64::NAN), (0.0, 0.0));
        // Huge coordinates: compact labels, and a plot of positive width.
        let panel = Panel::new(
            "huge",
            Axis::range(-1.18e300, 1.18e300, "x"),
            Axis::range(-1.18e300, 1.18e300, "y"),
            Rect {
                left: 0.0,
                top: 0.0,
                width: 520.0,
                height: 400.0,
            },
        );
        assert!(
            panel.plot.width > 200.0 && panel.plot.height > 0.0,
            "{panel:?}"
        );
    }

    /// A span narrower than a pixel is drawn a pixel wide, inside the plot even at its right
    /// end (a graze in the run's last instant: clipped, it showed a hundredth of a pixel).
    #[test]
    fn a_brief_span_is_a_pixel_wide_inside_the_plot() {
        let outer = Rect {
            left: 0.0,
            top: 0.0,
            width: 520.0,
            height: 300.0,
        };
        let panel = Panel::new(
            "p",
            Axis::range(0.0, 100.0, "t"),
            Axis::range(0.0, 1.0, "y"),
            outer,
        );
        let right = panel.plot.left + panel.plot.width;
        for (from, to) in [(99.9999, 100.0), (100.0, 100.0), (0.0, 1e-9), (40.0, 40.0)] {
            let mut svg = String::new();
            panel.spans(&mut svg, "c", [(from, to, "t".to_string())].into_iter(), "");
            let attribute = |name: &str| -> f64 {
                let at = svg.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
                svg[at..].split('"').next().unwrap().parse().unwrap()
            };
            let (x, width) = (attribute("x"), attribute("width"));
            assert!(width >= 1.0, "{svg}");
            assert!(
                x >= panel.plot.left - 0.01 && x + width <= right + 0.01,
                "{svg}"
            );
        }
    }

    #[test]
    fn ranges_padded_past_the_largest_float_stay_finite() {
        let axes = [
            Axis::range(0.0, 1.7e308 * 1.08, "r"),
            Axis::linear([-1.7e308, 1.7e308].into_iter(), 0.06, "x"),
            Axis::positive([1.0, 1.7e308].into_iter(), "L"),
            Axis::signed([-1.7e308, -1.0, 1.7e308].into_iter(), "dL/dt"),
        ];
        for axis in axes {
            assert!(axis.lo.is_finite() && axis.hi.is_finite(), "{axis:?}");
            assert!(axis.lo < axis.hi, "{axis:?}");
            assert!(axis.ticks().len() >= 3, "{axis:?}: {:?}", axis.ticks());
        }
    }

    #[test]
    fn under_a_decade_the_axis_is_linear() {
        let axis = Axis::positive([3.0, 5.0, 40.0].into_iter(), "L");
        assert_eq!(axis.scale, Scale::Log);
        let axis = Axis::positive([3.0, 5.0, 8.0].into_iter(), "L");
        assert_eq!(axis.scale, Scale::Linear);
        assert!(axis.ticks().len() >= 3);
        // Never negative: L = 0 (a run that starts on the target) gets [0, 1], not [−0.5, 0.5].
        let zero = Axis::positive([0.0].into_iter(), "L");
        assert_eq!((zero.lo, zero.hi), (0.0, 1.0));
        assert!(Axis::positive([0.0, 0.5].into_iter(), "L").lo >= 0.0);
    }

    #[test]
    fn symlog_keeps_the_sign_and_zero() {
        let values = [-120.0, -3.0, -1e-4, -1e-7, 0.0];
        let axis = Axis::signed(values.into_iter(), "dL/dt");
        assert!(matches!(axis.scale, Scale::SymLog { .. }));
        let ticks = axis.ticks();
        assert!(ticks.len() >= 3, "{ticks:?}");
        assert!(ticks.iter().any(|(v, _)| *v == 0.0));
        assert!(ticks.iter().all(|(v, _)| *v <= axis.hi));
        // Monotone, and the ends map to 0 and 1.
        assert!(axis.fraction(-120.0) < axis.fraction(-3.0));
        assert!(axis.fraction(-1e-7) < axis.fraction(0.0));
        assert!(
            (axis.fraction(axis.lo)).abs() < 1e-12 && (axis.fraction(axis.hi) - 1.0).abs() < 1e-12
        );
        let flat = Axis::signed([-2.0, -3.0].into_iter(), "dL/dt");
        assert_eq!(flat.scale, Scale::Linear);
        assert!(flat.hi >= 0.0);
    }
}
