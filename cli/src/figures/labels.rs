//! Label placement: each label goes to the best of a set of candidate positions around its anchor
//! (rings of growing radius, eight to sixteen directions each), chosen greedily. A candidate is
//! free when it stays inside the drawing and clear of the disks (target, obstacles), the other
//! labels and the other anchors; among free candidates the nearest that crosses the fewest arm
//! segments wins. A label away from its anchor gets a leader line.

use std::collections::HashMap;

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
    /// Points a label should not cover, such as the arms' joints (counted like an anchor).
    pub points: Vec<(f64, f64)>,
}

/// How far around a label's box a point still counts as covered: the white halo of its text
/// (half its 5 px stroke) and a little more.
const HALO: f64 = 4.5;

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
const RINGS: [f64; 9] = [0.35, 1.0, 1.8, 2.8, 4.0, 5.5, 7.0, 9.0, 12.0];

/// Places one label of size `(width, height)` per anchor. A layout places the labels greedily in
/// some order, each clear of the ones before it, then moves each to its best place given all the
/// others, three rounds; of the layouts for four orders (as given, reversed, by x, by y) the
/// cheapest wins.
pub fn place(
    anchors: &[(f64, f64)],
    sizes: &[(f64, f64)],
    obstructions: &Obstructions,
    font: f64,
) -> Vec<Placed> {
    let count = anchors.len().min(sizes.len());
    let forward: Vec<usize> = (0..count).collect();
    let sorted = |key: fn(&(f64, f64)) -> f64| {
        let mut order = forward.clone();
        order.sort_by(|&a, &b| key(&anchors[a]).total_cmp(&key(&anchors[b])));
        order
    };
    let orders = [
        forward.clone(),
        forward.iter().rev().copied().collect(),
        sorted(|a| a.0),
        sorted(|a| a.1),
    ];
    // A candidate lies at most the outer ring and its box's diagonal from its anchor.
    let diagonal = sizes.iter().map(|&(w, h)| w.hypot(h)).fold(0.0, f64::max);
    let reach = RINGS[RINGS.len() - 1] * font + diagonal;
    let area = obstructions.area;
    let region = Bounds {
        left: area.left - reach,
        top: area.top - reach,
        width: area.width + 2.0 * reach,
        height: area.height + 2.0 * reach,
    };
    let disks = DiskGrid::new(&obstructions.disks, region);
    let context = Context {
        obstructions,
        disks: &disks,
        font,
    };
    orders
        .iter()
        .map(|order| layout(order, anchors, sizes, &context))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or_else(Vec::new, |(_, placed)| placed)
}

/// What every candidate of a figure is weighed against.
struct Context<'a> {
    obstructions: &'a Obstructions,
    /// `obstructions.disks`, bucketed.
    disks: &'a DiskGrid<'a>,
    font: f64,
}

/// One layout in `order`, and its cost.
fn layout(
    order: &[usize],
    anchors: &[(f64, f64)],
    sizes: &[(f64, f64)],
    context: &Context,
) -> (f64, Vec<Placed>) {
    let mut placed: Vec<Option<Placed>> = vec![None; order.len()];
    for &i in order {
        let others: Vec<Placed> = placed.iter().flatten().copied().collect();
        placed[i] = Some(best(i, anchors, sizes[i], &others, context).1);
    }
    let mut placed: Vec<Placed> = placed.into_iter().flatten().collect();
    let mut total = 0.0;
    for _ in 0..3 {
        total = 0.0;
        for &i in order {
            let others: Vec<Placed> = placed
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, p)| *p)
                .collect();
            let (cost, label) = best(i, anchors, sizes[i], &others, context);
            placed[i] = label;
            total += cost;
        }
    }
    (total, placed)
}

/// The cheapest candidate for label `i` given the labels `placed`.
fn best(
    i: usize,
    anchors: &[(f64, f64)],
    (w, h): (f64, f64),
    placed: &[Placed],
    context: &Context,
) -> (f64, Placed) {
    let (ax, ay) = anchors[i];
    let others: Vec<(f64, f64)> = anchors
        .iter()
        .enumerate()
        .filter(|&(j, _)| j != i)
        .map(|(_, &a)| a)
        .collect();
    let mut best: Option<(f64, Placed)> = None;
    for (ring, radius) in RINGS.iter().map(|r| r * context.font).enumerate() {
        let directions = if ring == 0 { 8 } else { 16 };
        for d in 0..directions {
            let angle = std::f64::consts::TAU * d as f64 / directions as f64;
            let bounds = candidate(ax, ay, w, h, radius, angle);
            let cost = cost(&bounds, (ax, ay), &others, placed, context)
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
    best.unwrap_or((f64::INFINITY, fallback))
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

/// A box's cost, in tiers: 10⁶ outside the drawing area (the text is lost); 10⁴ per disk or
/// label it covers (the text or the disk is hidden); 1000 per disk or label its leader line
/// passes through; 100 per other anchor or joint it covers or leader it crosses; 3 per arm segment it or
/// its leader crosses (worth moving three rings out for).
fn cost(
    bounds: &Bounds,
    anchor: (f64, f64),
    others: &[(f64, f64)],
    placed: &[Placed],
    context: &Context,
) -> f64 {
    let count = |n: usize, weight: f64| n as f64 * weight;
    let obstructions = context.obstructions;
    let outside = !obstructions.area.contains(bounds);
    let (nx, ny) = bounds.nearest(anchor.0, anchor.1);
    let leader = (anchor, (nx, ny));
    let box_reach = [bounds.left, bounds.top, bounds.right(), bounds.bottom()];
    let leader_reach = [
        anchor.0.min(nx),
        anchor.1.min(ny),
        anchor.0.max(nx),
        anchor.1.max(ny),
    ];
    let covered = (context.disks.near(box_reach))
        .filter(|d| bounds.meets_disk(d))
        .count()
        + placed
            .iter()
            .filter(|p| p.bounds.overlaps(bounds, 2.0))
            .count();
    let pierced = (context.disks.near(leader_reach))
        .filter(|d| leader_meets_disk(anchor, leader.1, d))
        .count()
        + placed
            .iter()
            .filter(|p| p.bounds.meets_segment(anchor, leader.1))
            .count();
    let near = |&&(x, y): &&(f64, f64)| {
        let (px, py) = bounds.nearest(x, y);
        (px - x).hypot(py - y) < 3.0
    };
    let tangled = others.iter().filter(near).count()
        + placed
            .iter()
            .filter(|p| {
                p.leader
                    .is_some_and(|end| crosses(anchor, leader.1, p.anchor, end))
            })
            .count();
    let covers = |&&(x, y): &&(f64, f64)| {
        let (px, py) = bounds.nearest(x, y);
        (px - x).hypot(py - y) < HALO && (x - anchor.0).hypot(y - anchor.1) > 1.0
    };
    let tangled = tangled + obstructions.points.iter().filter(covers).count();
    let crossings = obstructions
        .segments
        .iter()
        .filter(|(a, b)| bounds.meets_segment(*a, *b) || crosses(anchor, leader.1, *a, *b))
        .count();
    count(usize::from(outside), 1e6)
        + count(covered, 1e4)
        + count(pierced, 1000.0)
        + count(tangled, 100.0)
        + count(crossings, 2.0)
}

/// Which labels to draw where many crowd together: in the order given (of priority), a label is
/// kept when its box stays `gap` clear of every box kept before it, so that a dense field of disks shows a readable
/// subset of its names instead of a solid smear (10⁵ obstacle names drew a filled ring). Kept
/// boxes are bucketed by their top-left corner on cells as large as the largest box and the gap,
/// so a box that overlaps one lies in the nine cells around it: linear in the count.
pub fn thin(boxes: &[Bounds], gap: f64) -> Vec<bool> {
    let largest = boxes
        .iter()
        .map(|b| b.width.max(b.height))
        .fold(0.0, f64::max);
    let cell = largest + gap;
    let key = |b: &Bounds| {
        (
            (b.left / cell).floor() as i64,
            (b.top / cell).floor() as i64,
        )
    };
    let mut kept = vec![false; boxes.len()];
    let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for i in 0..boxes.len() {
        let (column, row) = key(&boxes[i]);
        let neighbours = (-1..=1).flat_map(|dc| {
            (-1..=1).map(move |dr| (column.saturating_add(dc), row.saturating_add(dr)))
        });
        let clear = neighbours
            .filter_map(|cell| cells.get(&cell))
            .flatten()
            .all(|&j| !boxes[i].overlaps(&boxes[j], gap));
        if clear {
            kept[i] = true;
            cells.entry((column, row)).or_default().push(i);
        }
    }
    kept
}

/// The disks on a grid of square cells over a region, each in the cells its box grown by
/// [`DISK_MARGIN`] touches, so that a candidate tests only the disks near it: testing every disk
/// for every candidate took 45 s for one figure of 10⁵ obstacles. A disk spread over more than
/// [`SPREAD_MAX`] cells is tested always; one outside the region never (a candidate there lies
/// beyond every anchor's reach).
struct DiskGrid<'a> {
    disks: &'a [Disk],
    region: Bounds,
    columns: usize,
    rows: usize,
    /// Per cell, its disks: index, and the first column and row of the disk's cells.
    cells: Vec<Vec<(u32, u16, u16)>>,
    everywhere: Vec<u32>,
}

/// The side of a [`DiskGrid`] cell, in pixels.
const CELL: f64 = 32.0;
/// The most cells of a side in a [`DiskGrid`].
const CELLS_MAX: usize = 256;
/// The most cells a disk is bucketed in; a larger one is tested for every candidate.
const SPREAD_MAX: usize = 64;
/// How far from a disk's edge a box or a leader still counts as meeting it (`meets_disk`,
/// `leader_meets_disk`), and a little more.
const DISK_MARGIN: f64 = 3.5;

impl<'a> DiskGrid<'a> {
    fn new(disks: &'a [Disk], region: Bounds) -> Self {
        let side = |length: f64| ((length / CELL).ceil() as usize).clamp(1, CELLS_MAX);
        let (columns, rows) = (side(region.width), side(region.height));
        let mut grid = DiskGrid {
            disks,
            region,
            columns,
            rows,
            cells: vec![Vec::new(); columns * rows],
            everywhere: Vec::new(),
        };
        for (index, d) in (0u32..).zip(disks) {
            let grown = d.r + DISK_MARGIN;
            let Some([c0, r0, c1, r1]) =
                grid.span([d.cx - grown, d.cy - grown, d.cx + grown, d.cy + grown])
            else {
                continue;
            };
            if (c1 - c0 + 1) * (r1 - r0 + 1) > SPREAD_MAX {
                grid.everywhere.push(index);
                continue;
            }
            for row in r0..=r1 {
                for column in c0..=c1 {
                    grid.cells[row * columns + column].push((index, c0 as u16, r0 as u16));
                }
            }
        }
        grid
    }

    /// The cells that the box `[left, top, right, bottom]` touches, clipped to the region.
    fn span(&self, [left, top, right, bottom]: [f64; 4]) -> Option<[usize; 4]> {
        let region = &self.region;
        if !(right >= region.left
            && left <= region.right()
            && bottom >= region.top
            && top <= region.bottom())
        {
            return None;
        }
        let cell = |offset: f64, cells: usize| ((offset / CELL).max(0.0) as usize).min(cells - 1);
        Some([
            cell(left - region.left, self.columns),
            cell(top - region.top, self.rows),
            cell(right - region.left, self.columns),
            cell(bottom - region.top, self.rows),
        ])
    }

    /// Each disk bucketed where the box `[left, top, right, bottom]` lies, once: a disk is
    /// taken in the first of its cells that the box touches.
    fn near(&self, reach: [f64; 4]) -> impl Iterator<Item = &Disk> {
        let span = self.span(reach);
        let bucketed = span.into_iter().flat_map(move |[c0, r0, c1, r1]| {
            (r0..=r1).flat_map(move |row| {
                (c0..=c1).flat_map(move |column| {
                    self.cells[row * self.columns + column]
                        .iter()
                        .filter(move |&&(_, first_column, first_row)| {
                            column == c0.max(first_column.into()) && row == r0.max(first_row.into())
                        })
                        .map(|&(index, ..)| index)
                })
            })
        });
        (self.everywhere.iter().copied())
            .chain(bucketed)
            .map(|index| &self.disks[index as usize])
    }
}

/// Whether the leader from `anchor` to `end` passes through `disk` (a leader from inside a disk,
/// such as the end effector's in the target, may leave it).
fn leader_meets_disk(anchor: (f64, f64), end: (f64, f64), disk: &Disk) -> bool {
    let (dx, dy) = (end.0 - anchor.0, end.1 - anchor.1);
    let length2 = dx * dx + dy * dy;
    let outside = (anchor.0 - disk.cx).hypot(anchor.1 - disk.cy) > disk.r;
    if !outside || length2 == 0.0 {
        return false;
    }
    let u = (((disk.cx - anchor.0) * dx + (disk.cy - anchor.1) * dy) / length2).clamp(0.0, 1.0);
    let (x, y) = (anchor.0 + u * dx, anchor.1 + u * dy);
    (x - disk.cx).hypot(y - disk.cy) < disk.r + 3.0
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
    use proptest::prelude::*;

    proptest! {
        /// The kept labels keep the gap between each other, and every dropped one is too near a
        /// kept one (as a brute-force scan in the same order decides), for boxes of mixed sizes
        /// and a gap.
        #[test]
        fn thinning_keeps_the_labels_a_scan_keeps(
            boxes in prop::collection::vec((-100.0..500.0f64, -100.0..400.0f64, 0.0..60.0f64, 0.0..20.0f64), 0..80),
            gap in 0.0..10.0f64,
        ) {
            let boxes: Vec<Bounds> = boxes
                .into_iter()
                .map(|(left, top, width, height)| Bounds { left, top, width, height })
                .collect();
            let kept = thin(&boxes, gap);
            let mut scan: Vec<usize> = Vec::new();
            for i in 0..boxes.len() {
                if scan.iter().all(|&j| !boxes[i].overlaps(&boxes[j], gap)) {
                    scan.push(i);
                }
            }
            for (i, &k) in kept.iter().enumerate() {
                prop_assert_eq!(k, scan.contains(&i), "box {} {:?}", i, boxes[i]);
            }
        }

        /// The grid finds, once each, every disk whose box grown by the margin meets a box in
        /// its region: the disks a brute-force scan finds, small and large (tested always),
        /// inside and across the region's edges.
        #[test]
        fn the_disk_grid_finds_each_disk_near_a_box_once(
            disks in prop::collection::vec((-100.0..500.0f64, -100.0..400.0f64, 0.0..120.0f64), 0..60),
            (x, y, w, h) in (-50.0..450.0f64, -50.0..350.0f64, 0.0..200.0f64, 0.0..120.0f64),
        ) {
            let disks: Vec<Disk> = disks.into_iter().map(|(cx, cy, r)| Disk { cx, cy, r }).collect();
            let grid = DiskGrid::new(&disks, area());
            let reach = [x, y, x + w, y + h];
            let mut found: Vec<usize> = grid
                .near(reach)
                .map(|d| disks.iter().position(|e| std::ptr::eq(d, e)).unwrap())
                .collect();
            found.sort_unstable();
            let a = area();
            for (index, d) in disks.iter().enumerate() {
                let grown = d.r + DISK_MARGIN;
                // The disk's grown box, the box and the region have a point in common.
                let meets = (d.cx - grown).max(x).max(a.left) <= (d.cx + grown).min(x + w).min(a.right())
                    && (d.cy - grown).max(y).max(a.top) <= (d.cy + grown).min(y + h).min(a.bottom());
                let times = found.iter().filter(|&&i| i == index).count();
                prop_assert!(times <= 1, "disk {} {:?} found {} times", index, d, times);
                prop_assert!(!meets || times == 1, "disk {} {:?} missed", index, d);
            }
        }
    }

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
            points: Vec::new(),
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
            points: Vec::new(),
        };
        let placed = place(&[(100.0, 100.0)], &[(60.0, 18.0)], &obstructions, 18.0);
        assert_eq!(placed[0].leader, None);
        let (x, y) = placed[0].bounds.nearest(100.0, 100.0);
        assert!((x - 100.0).hypot(y - 100.0) < 10.0);
    }

    #[test]
    fn leaders_do_not_cross_disks() {
        let disk = Disk {
            cx: 50.0,
            cy: 50.0,
            r: 10.0,
        };
        assert!(leader_meets_disk((30.0, 50.0), (70.0, 50.0), &disk));
        assert!(!leader_meets_disk((30.0, 30.0), (70.0, 30.0), &disk));
        assert!(
            !leader_meets_disk((50.0, 50.0), (90.0, 50.0), &disk),
            "from inside"
        );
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
