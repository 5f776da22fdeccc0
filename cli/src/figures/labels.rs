//! Label placement: each label goes to the best of a set of candidate positions around its anchor
//! (rings of growing radius, eight to sixteen directions each), chosen greedily. A candidate is
//! free when it stays inside the drawing and clear of the disks (target, obstacles), the other
//! labels and the other anchors; among free candidates the nearest that crosses the fewest arm
//! segments wins. A label away from its anchor gets a leader line.

/// An axis-aligned box in SVG pixels (y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Left edge.
    pub left: f64,
    /// Top edge.
    pub top: f64,
    /// Width.
    pub width: f64,
    /// Height.
    pub height: f64,
}

impl Bounds {
    fn right(&self) -> f64 {
        self.left + self.width
    }
    fn bottom(&self) -> f64 {
        self.top + self.height
    }

    /// Whether the two boxes, each grown by `gap`, overlap.
    pub fn overlaps(&self, other: &Bounds, gap: f64) -> bool {
        self.left - gap < other.right()
            && other.left - gap < self.right()
            && self.top - gap < other.bottom()
            && other.top - gap < self.bottom()
    }

    fn contains(&self, other: &Bounds) -> bool {
        other.left >= self.left
            && other.top >= self.top
            && other.right() <= self.right()
            && other.bottom() <= self.bottom()
    }

    /// The point of the box nearest to `(x, y)`.
    pub fn nearest(&self, x: f64, y: f64) -> (f64, f64) {
        (
            x.clamp(self.left, self.right()),
            y.clamp(self.top, self.bottom()),
        )
    }

    fn meets_disk(&self, disk: &Disk) -> bool {
        let (x, y) = self.nearest(disk.cx, disk.cy);
        (x - disk.cx).hypot(y - disk.cy) < disk.r + 2.0
    }

    /// Whether the segment from `a` to `b` passes through the box (Liang–Barsky clipping).
    fn meets_segment(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-dx, a.0 - self.left),
            (dx, self.right() - a.0),
            (-dy, a.1 - self.top),
            (dy, self.bottom() - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else if p < 0.0 {
                t0 = t0.max(q / p);
            } else {
                t1 = t1.min(q / p);
            }
        }
        t0 <= t1
    }
}

/// A disk in SVG pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disk {
    /// Centre x.
    pub cx: f64,
    /// Centre y.
    pub cy: f64,
    /// Radius.
    pub r: f64,
}

/// What a label must keep clear of, and where it must stay.
#[derive(Clone, Debug)]
pub struct Obstructions {
    /// The drawing area the labels stay inside.
    pub area: Bounds,
    /// Disks no label may touch.
    pub disks: Vec<Disk>,
    /// Segments a label should not cross (counted, not forbidden).
    pub segments: Vec<((f64, f64), (f64, f64))>,
}

/// A placed label: its box and, when it sits away from its anchor, a leader line's end on the box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    /// The text's box; the text starts at its left edge, its baseline at `top + 0.8 · size`.
    pub bounds: Bounds,
    /// The end of the leader line from the anchor, if any.
    pub leader: Option<(f64, f64)>,
    /// The anchor.
    pub anchor: (f64, f64),
}

/// Radii (in font sizes) of the candidate rings; beyond the first a leader line is drawn.
const RINGS: [f64; 6] = [0.35, 1.0, 1.8, 2.8, 4.0, 5.5];

/// Places one label of size `(width, height)` per anchor: greedily in order, each clear of the
/// ones before it, then three rounds of moving each label to its best place given all the others.
pub fn place(
    anchors: &[(f64, f64)],
    sizes: &[(f64, f64)],
    obstructions: &Obstructions,
    font: f64,
) -> Vec<Placed> {
    let count = anchors.len().min(sizes.len());
    let mut placed: Vec<Placed> = Vec::with_capacity(count);
    for (i, &size) in sizes.iter().enumerate().take(count) {
        let label = best(i, anchors, size, &placed, obstructions, font);
        placed.push(label);
    }
    for _ in 0..3 {
        for i in 0..count {
            let others: Vec<Placed> = placed
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, p)| *p)
                .collect();
            placed[i] = best(i, anchors, sizes[i], &others, obstructions, font);
        }
    }
    placed
}

/// The cheapest candidate for label `i` given the labels `placed`.
fn best(
    i: usize,
    anchors: &[(f64, f64)],
    (w, h): (f64, f64),
    placed: &[Placed],
    obstructions: &Obstructions,
    font: f64,
) -> Placed {
    let (ax, ay) = anchors[i];
    let others: Vec<(f64, f64)> = anchors
        .iter()
        .enumerate()
        .filter(|&(j, _)| j != i)
        .map(|(_, &a)| a)
        .collect();
    let mut best: Option<(f64, Placed)> = None;
    for (ring, radius) in RINGS.iter().map(|r| r * font).enumerate() {
        let directions = if ring == 0 { 8 } else { 16 };
        for d in 0..directions {
            let angle = std::f64::consts::TAU * d as f64 / directions as f64;
            let bounds = candidate(ax, ay, w, h, radius, angle);
            let cost = cost(&bounds, (ax, ay), &others, placed, obstructions)
                + ring as f64 * 0.6
                + d as f64 * 1e-3;
            if best.is_none_or(|(c, _)| cost < c) {
                let leader = (ring > 0).then(|| bounds.nearest(ax, ay));
                best = Some((
                    cost,
                    Placed {
                        bounds,
                        leader,
                        anchor: (ax, ay),
                    },
                ));
            }
        }
    }
    let fallback = Placed {
        bounds: candidate(ax, ay, w, h, 0.0, 0.0),
        leader: None,
        anchor: (ax, ay),
    };
    best.map_or(fallback, |(_, p)| p)
}

/// The box whose edge point in direction `angle` (y down) lies `radius` from the anchor.
fn candidate(ax: f64, ay: f64, w: f64, h: f64, radius: f64, angle: f64) -> Bounds {
    let (dx, dy) = (angle.cos(), -angle.sin());
    let (px, py) = (ax + radius * dx, ay + radius * dy);
    // Box corners follow the direction: to the right of the anchor the box starts at px, to the
    // left it ends there, straight above or below it is centred.
    let left = px - w * 0.5 * (1.0 - dx.signum() * (dx.abs() > 0.3) as i32 as f64);
    let top = py - h * 0.5 * (1.0 - dy.signum() * (dy.abs() > 0.3) as i32 as f64);
    Bounds {
        left,
        top,
        width: w,
        height: h,
    }
}

/// A box's cost: 1000 per forbidden overlap, or leader line through another label or across
/// another leader (so that a crowded figure still gets its least bad place), 3 per crossed
/// segment (worth moving five rings out for).
fn cost(
    bounds: &Bounds,
    anchor: (f64, f64),
    others: &[(f64, f64)],
    placed: &[Placed],
    obstructions: &Obstructions,
) -> f64 {
    let mut hard = 0usize;
    hard += usize::from(!obstructions.area.contains(bounds));
    hard += obstructions
        .disks
        .iter()
        .filter(|d| bounds.meets_disk(d))
        .count();
    hard += placed
        .iter()
        .filter(|p| p.bounds.overlaps(bounds, 2.0))
        .count();
    hard += others
        .iter()
        .filter(|&&(x, y)| {
            let (nx, ny) = bounds.nearest(x, y);
            (nx - x).hypot(ny - y) < 3.0
        })
        .count();
    let (nx, ny) = bounds.nearest(anchor.0, anchor.1);
    let crossings = obstructions
        .segments
        .iter()
        .filter(|(a, b)| bounds.meets_segment(*a, *b) || crosses(anchor, (nx, ny), *a, *b))
        .count();
    let leader_crosses = placed
        .iter()
        .filter(|p| {
            p.bounds.meets_segment(anchor, (nx, ny))
                || p.leader
                    .is_some_and(|end| crosses(anchor, (nx, ny), p.anchor, end))
        })
        .count();
    1000.0 * (hard + leader_crosses) as f64 + 3.0 * crossings as f64
}

/// Whether segments `p–q` and `a–b` cross properly (touching at an end does not count, so a
/// leader may start on the arm it labels).
fn crosses(p: (f64, f64), q: (f64, f64), a: (f64, f64), b: (f64, f64)) -> bool {
    let side = |o: (f64, f64), u: (f64, f64), v: (f64, f64)| {
        (u.0 - o.0) * (v.1 - o.1) - (u.1 - o.1) * (v.0 - o.0)
    };
    let (d1, d2) = (side(a, b, p), side(a, b, q));
    let (d3, d4) = (side(p, q, a), side(p, q, b));
    d1 * d2 < -1e-9 && d3 * d4 < -1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area() -> Bounds {
        Bounds {
            left: 0.0,
            top: 0.0,
            width: 400.0,
            height: 300.0,
        }
    }

    #[test]
    fn crowded_anchors_get_disjoint_labels_clear_of_the_disks() {
        // Seven anchors within a few pixels of each other, beside a disk: the old scheme stacked
        // them on the disk.
        let anchors: Vec<(f64, f64)> = (0..7)
            .map(|i| (200.0 + i as f64, 150.0 - i as f64))
            .collect();
        let sizes = vec![(90.0, 18.0); 7];
        let disk = Disk {
            cx: 215.0,
            cy: 150.0,
            r: 12.0,
        };
        let obstructions = Obstructions {
            area: area(),
            disks: vec![disk],
            segments: vec![((0.0, 300.0), (200.0, 150.0))],
        };
        let placed = place(&anchors, &sizes, &obstructions, 18.0);
        assert_eq!(placed.len(), 7);
        for (i, a) in placed.iter().enumerate() {
            assert!(!a.bounds.meets_disk(&disk), "label {i} on the disk");
            assert!(area().contains(&a.bounds));
            for b in &placed[i + 1..] {
                assert!(!a.bounds.overlaps(&b.bounds, 0.0), "{a:?} {b:?}");
            }
        }
        assert!(placed.iter().any(|p| p.leader.is_some()));
    }

    #[test]
    fn a_lone_label_sits_next_to_its_anchor() {
        let obstructions = Obstructions {
            area: area(),
            disks: Vec::new(),
            segments: Vec::new(),
        };
        let placed = place(&[(100.0, 100.0)], &[(60.0, 18.0)], &obstructions, 18.0);
        assert_eq!(placed[0].leader, None);
        let (x, y) = placed[0].bounds.nearest(100.0, 100.0);
        assert!((x - 100.0).hypot(y - 100.0) < 10.0);
    }

    #[test]
    fn segments_through_boxes_are_found() {
        let b = Bounds {
            left: 10.0,
            top: 10.0,
            width: 10.0,
            height: 10.0,
        };
        assert!(b.meets_segment((0.0, 0.0), (30.0, 30.0)));
        assert!(!b.meets_segment((0.0, 0.0), (30.0, 0.0)));
        assert!(!b.meets_segment((0.0, 25.0), (5.0, 30.0)));
    }
}
