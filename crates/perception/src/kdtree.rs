//! A static k-d tree over points of `D` coordinates: median splits on the
//! axis of widest spread, leaves of at most [`LEAF`] points stored
//! contiguously, and queries that visit the nearer side first and skip a
//! side once the box around it lies beyond the current search radius (the
//! distance to that box kept exactly, one offset per axis, rather than
//! bounded by the last split alone). Every point's `k` nearest at once
//! ([`KdTree::for_each_nearest`]) gathers around a guessed reach and
//! selects, rather than keeping a sorted list through each search.
//!
//! Ours rather than a crate's because the k-nearest query is what normals,
//! outlier removal and FPFH pay for, and the crate measured first (kiddo
//! 5.3) took 15–18 µs per 20-nearest query on a depth cloud of 300 000
//! points (docs/performance.md); this one is checked against brute force
//! by the property tests here and in `neighbours.rs` and `features.rs`.

/// Most points in a leaf.
const LEAF: usize = 16;

/// How far, in squared distance, [`KdTree::for_each_nearest`] first looks
/// around a leaf, as a multiple of the last point's `k`-th squared
/// distance.
const PREDICTED_REACH: f64 = 1.5;

/// Most points [`KdTree::for_each_nearest`] gathers around a leaf, as a
/// multiple of `k` per point of the leaf, before it gives up its guess
/// (after an isolated point, the guess can take in the whole cloud).
const GATHER_CAP: usize = 4;

/// How much a box's squared distance, summed axis by axis as the search
/// goes down, may exceed the distance of a point inside it by rounding:
/// a few units in the last place of the bound it is compared with. Boxes
/// within this factor of the bound are visited. A zero bound (points
/// repeated) stays zero, so those are still cut.
const GAP_SLACK: f64 = 1.0 + 1e-12;

/// Deepest node: one deeper is made a leaf, however many points it holds,
/// so the recursive search is bounded. Median splits halve, so only
/// degenerate inputs (long runs of equal coordinates) come near it.
const MAX_DEPTH: usize = 96;

#[derive(Debug, Clone, Copy)]
enum Node {
    /// Points `start..end` of the reordered arrays.
    Leaf { start: usize, end: usize },
    /// Children `left` and `left + 1`: the left one's points have
    /// `coordinate[axis] ≤ low`, the right one's `≥ high`, `low ≤ high`
    /// (equal where all the points are one).
    Split {
        axis: usize,
        low: f64,
        high: f64,
        left: usize,
    },
}

/// The tree. Built by [`KdTree::new`] from at least one finite point.
///
/// Points are known by their *slot*, their place in the tree's own order
/// (leaf by leaf, so neighbouring slots are neighbouring points): querying
/// slot after slot reuses what the cache holds. [`KdTree::index`] maps a
/// slot to the caller's index.
#[derive(Debug, Clone)]
pub(crate) struct KdTree<const D: usize> {
    /// The points, reordered so that each leaf's are contiguous.
    points: Vec<[f64; D]>,
    /// The caller's index of each slot.
    index: Vec<usize>,
    nodes: Vec<Node>,
}

fn distance2<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        let d = a[k] - b[k];
        s += d * d;
    }
    s
}

/// The `k` best `(distance², slot)` so far, sorted ascending.
struct Best<'a> {
    k: usize,
    items: &'a mut Vec<(f64, usize)>,
    /// The last item's distance² once there are `k`, infinity before.
    worst: f64,
}

impl<const D: usize> KdTree<D> {
    /// A tree over `points` (finite, non-empty: the callers check).
    pub(crate) fn new(points: &[[f64; D]]) -> Self {
        // (point, caller's index) pairs, moved as the splits go: the
        // comparisons read the entries themselves, not through an index.
        let mut order: Vec<([f64; D], usize)> =
            points.iter().copied().zip(0..points.len()).collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 1);
        nodes.push(Node::Leaf {
            start: 0,
            end: points.len(),
        });
        // Explicit stack of (slot in `nodes`, start, end, depth).
        let mut stack = vec![(0usize, 0usize, points.len(), 0usize)];
        while let Some((slot, start, end, depth)) = stack.pop() {
            nodes[slot] = Node::Leaf { start, end };
            if end - start <= LEAF || depth >= MAX_DEPTH {
                continue;
            }
            let slice = &mut order[start..end];
            let Some((axis, low, high, split)) = split(slice) else {
                continue;
            };
            let left = nodes.len();
            nodes.push(Node::Leaf { start, end: start });
            nodes.push(Node::Leaf { start, end: start });
            nodes[slot] = Node::Split {
                axis,
                low,
                high,
                left,
            };
            stack.push((left, start, start + split, depth + 1));
            stack.push((left + 1, start + split, end, depth + 1));
        }
        let (points, index) = order.into_iter().unzip();
        Self {
            points,
            index,
            nodes,
        }
    }

    /// The point in `slot`.
    pub(crate) fn point(&self, slot: usize) -> &[f64; D] {
        &self.points[slot]
    }

    /// The caller's index of the point in `slot`.
    pub(crate) fn index(&self, slot: usize) -> usize {
        self.index[slot]
    }

    /// The `k` nearest points as `(index, distance²)`, nearest first.
    pub(crate) fn nearest(&self, q: &[f64; D], k: usize) -> Vec<(usize, f64)> {
        let mut found = Vec::with_capacity(k.min(self.points.len()) + 1);
        self.nearest_slots(q, k, &mut found);
        found
            .into_iter()
            .map(|(d2, slot)| (self.index[slot], d2))
            .collect()
    }

    /// The `k` nearest points into `found` as `(distance², slot)`, nearest
    /// first; `found`'s old contents are dropped, its memory reused.
    pub(crate) fn nearest_slots(&self, q: &[f64; D], k: usize, found: &mut Vec<(f64, usize)>) {
        found.clear();
        if k == 0 {
            return;
        }
        let mut best = Best {
            k,
            items: found,
            worst: f64::INFINITY,
        };
        self.search(0, q, &mut best, 0.0, &mut [0.0; D]);
    }

    /// Every slot's `k` nearest points (itself among them), leaf by leaf:
    /// `each(slot, found)` once per slot, with `found` as `(distance²,
    /// slot)` in no order, exact as [`KdTree::nearest_slots`]'s (ties at
    /// the `k`-th distance may pick other slots).
    ///
    /// A leaf's points lie close together and see about as many points
    /// around them as the leaf before, so for each leaf one traversal
    /// gathers the points within [`PREDICTED_REACH`] times the last
    /// `k`-th squared distance of the leaf's box; each of its points then
    /// keeps those within that of itself and, when there are at least `k`,
    /// selects the nearest `k`. That costs far less than a search per
    /// point keeping a sorted list under a shrinking bound, which moves
    /// half the list on every point it takes. A guess that holds too few
    /// points, or more than [`GATHER_CAP`] times `k` per point of the
    /// leaf, falls back to that search.
    pub(crate) fn for_each_nearest(&self, k: usize, mut each: impl FnMut(usize, &[(f64, usize)])) {
        let n = self.points.len();
        let k = k.min(n);
        if k == 0 {
            return;
        }
        // Leaves in slot order: neighbouring leaves are neighbouring boxes.
        let mut leaves: Vec<(usize, usize)> = self
            .nodes
            .iter()
            .filter_map(|node| match *node {
                Node::Leaf { start, end } if end > start => Some((start, end)),
                _ => None,
            })
            .collect();
        leaves.sort_unstable();
        let mut around: Vec<([f64; D], usize)> = Vec::new();
        let mut found: Vec<(f64, usize)> = Vec::new();
        let mut last = f64::INFINITY;
        for (start, end) in leaves {
            let r2 = last * PREDICTED_REACH;
            let cap = GATHER_CAP
                .saturating_mul(k)
                .saturating_mul(end - start)
                .min(n);
            let gathered = r2.is_finite() && self.gather_around(start..end, r2, cap, &mut around);
            for slot in start..end {
                let q = &self.points[slot];
                found.clear();
                if gathered {
                    // Written whether kept or not, the count moved by the
                    // test: a branch on it would be mispredicted often.
                    found.resize(around.len(), (0.0, 0));
                    let mut kept = 0;
                    for (p, s) in &around {
                        let d2 = distance2(p, q);
                        found[kept] = (d2, *s);
                        kept += usize::from(d2 <= r2);
                    }
                    found.truncate(kept);
                }
                if found.len() >= k {
                    found.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
                    found.truncate(k);
                } else {
                    self.nearest_slots(q, k, &mut found);
                }
                last = found.last().map_or(f64::INFINITY, |f| f.0);
                each(slot, &found);
            }
        }
    }

    /// The points within `r2` (distance²) of the box around the points in
    /// `slots`, into `around` as `(point, slot)`; false, with `around`
    /// incomplete, once there are more than `cap`.
    fn gather_around(
        &self,
        slots: core::ops::Range<usize>,
        r2: f64,
        cap: usize,
        around: &mut Vec<([f64; D], usize)>,
    ) -> bool {
        let (lo, hi) = bounds(&self.points[slots]);
        around.clear();
        // A hair wider than asked: the box's pruning must not lose, to
        // rounding, a point that one of the box's points finds within r2.
        let mut boxed = BoxGather {
            lo,
            hi,
            r2: r2 * (1.0 + 1e-9),
            cap,
            around,
        };
        self.search_box(0, &mut boxed, 0.0, &mut [0.0; D])
    }

    /// [`KdTree::search`] for a box: every point within its `r2`, down
    /// from `node`; false once there are more than its cap.
    fn search_box(
        &self,
        node: usize,
        boxed: &mut BoxGather<'_, D>,
        gap2: f64,
        offset: &mut [f64; D],
    ) -> bool {
        match self.nodes[node] {
            Node::Leaf { start, end } => {
                // Each point written, the count moved by the test, as in
                // `for_each_nearest`.
                let around = &mut *boxed.around;
                let mut kept = around.len();
                around.resize(kept + (end - start), ([0.0; D], 0));
                for (p, slot) in self.points[start..end].iter().zip(start..) {
                    let mut d2 = 0.0;
                    for ((v, lo), hi) in p.iter().zip(&boxed.lo).zip(&boxed.hi) {
                        let d = (lo - v).max(v - hi).max(0.0);
                        d2 += d * d;
                    }
                    around[kept] = (*p, slot);
                    kept += usize::from(d2 <= boxed.r2);
                }
                around.truncate(kept);
                kept <= boxed.cap
            }
            Node::Split {
                axis,
                low,
                high,
                left,
            } => {
                let old = offset[axis];
                let sides = [
                    (left, (boxed.lo[axis] - low).max(0.0)),
                    (left + 1, (high - boxed.hi[axis]).max(0.0)),
                ];
                for (child, d) in sides {
                    let child_gap2 = gap2 - old * old + d * d;
                    if child_gap2 <= boxed.r2 {
                        offset[axis] = d;
                        let complete = self.search_box(child, boxed, child_gap2, offset);
                        offset[axis] = old;
                        if !complete {
                            return false;
                        }
                    }
                }
                true
            }
        }
    }

    /// The nearest point within `r2` (distance²) as `(index, distance²)`;
    /// `None` when there is none. An infinite `r2` finds the nearest.
    pub(crate) fn nearest_within(&self, q: &[f64; D], r2: f64) -> Option<(usize, f64)> {
        let mut one = Nearest { slot: None, d2: r2 };
        self.search(0, q, &mut one, 0.0, &mut [0.0; D]);
        one.slot.map(|s| (self.index[s], one.d2))
    }

    /// The nearest point as `(index, distance²)`.
    pub(crate) fn nearest_one(&self, q: &[f64; D]) -> (usize, f64) {
        self.nearest_within(q, f64::INFINITY)
            .unwrap_or((0, f64::INFINITY))
    }

    /// Indices of the points within `r2` (distance²) of `q`, in no order.
    pub(crate) fn within(&self, q: &[f64; D], r2: f64) -> Vec<usize> {
        let mut found = Vec::new();
        self.within_slots(q, r2, usize::MAX, &mut found);
        found.into_iter().map(|j| self.index[j]).collect()
    }

    /// [`KdTree::within`] by slot, appended to `found`, or false once
    /// there are more than `most` (the search then stops, and `found`
    /// holds some of them).
    pub(crate) fn within_slots(
        &self,
        q: &[f64; D],
        r2: f64,
        most: usize,
        found: &mut Vec<usize>,
    ) -> bool {
        let mut inside = Within {
            r2,
            found,
            room: most,
        };
        self.search(0, q, &mut inside, 0.0, &mut [0.0; D]);
        inside.r2 != f64::NEG_INFINITY
    }

    /// Offers `visitor` every point of the leaves under `node` whose box
    /// can hold points within its current bound of `q`, nearer side first.
    /// `gap2` is the squared distance from `q` to the node's box and
    /// `offset` its per-axis parts. Recursion is as deep as the tree, at
    /// most [`MAX_DEPTH`].
    fn search(
        &self,
        node: usize,
        q: &[f64; D],
        visitor: &mut impl Visitor,
        gap2: f64,
        offset: &mut [f64; D],
    ) {
        match self.nodes[node] {
            Node::Leaf { start, end } => {
                // Distances first, in a loop without branches, then the
                // offers of only those within the bound, found by a mask:
                // most points of a leaf are not, and a branch per point
                // on that is mispredicted half the time.
                let mut at = start;
                for chunk in self.points[start..end].chunks(LEAF) {
                    let mut d2 = [f64::INFINITY; LEAF];
                    for (d, p) in d2.iter_mut().zip(chunk) {
                        *d = distance2(p, q);
                    }
                    let bound = visitor.bound();
                    let mut inside = 0u32;
                    for (j, &d) in d2[..chunk.len()].iter().enumerate() {
                        inside |= u32::from(d <= bound) << j;
                    }
                    while inside != 0 {
                        let j = inside.trailing_zeros() as usize;
                        visitor.offer(at + j, d2[j]);
                        inside &= inside - 1;
                    }
                    at += chunk.len();
                }
            }
            Node::Split {
                axis,
                low,
                high,
                left,
            } => {
                // The far child's box starts at its own extreme point, not
                // at the split: on a surface cloud that gap is often wide.
                let (to_left, to_right) = (q[axis] - low, q[axis] - high);
                let (near, far, d) = if to_right < 0.0 {
                    (left, left + 1, to_right)
                } else {
                    (left + 1, left, to_left)
                };
                self.search(near, q, visitor, gap2, offset);
                // The far box differs from this one only along `axis`.
                let old = offset[axis];
                let far_gap2 = gap2 - old * old + d * d;
                if visitor.reaches(far_gap2) {
                    offset[axis] = d;
                    self.search(far, q, visitor, far_gap2, offset);
                    offset[axis] = old;
                }
            }
        }
    }
}

/// The smallest and largest coordinate along each axis of `points`
/// (infinities the wrong way round for none).
fn bounds<'a, const D: usize>(
    points: impl IntoIterator<Item = &'a [f64; D]>,
) -> ([f64; D], [f64; D]) {
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    for p in points {
        for k in 0..D {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// The split of `slice` (more than one leaf's worth of `(point, index)`)
/// at the median of the widest axis, the points below it moved to the
/// front, as `(axis, largest coordinate below, smallest above, count
/// below)`. When every point is the same it halves them by count, both
/// bounds that point's coordinate: a cloud of one repeated point still
/// gets leaves of [`LEAF`], so no search scans all of it; `None` only
/// when there is no axis (`D = 0`).
fn split<const D: usize>(slice: &mut [([f64; D], usize)]) -> Option<(usize, f64, f64, usize)> {
    let (lo, hi) = bounds(slice.iter().map(|(p, _)| p));
    let axis = (0..D).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))?;
    let mid = slice.len() / 2;
    if hi[axis] <= lo[axis] {
        return Some((axis, lo[axis], lo[axis], mid));
    }
    slice.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    let value = slice[mid].0[axis];
    // Everything left of `mid` is ≤ value; move the equal ones right of
    // the split so that `< value` goes left exactly.
    let (mut below, mut low) = (0, f64::NEG_INFINITY);
    for j in 0..mid {
        let v = slice[j].0[axis];
        if v < value {
            slice.swap(below, j);
            below += 1;
            low = low.max(v);
        }
    }
    if below > 0 {
        return Some((axis, low, value, below));
    }
    // The median is the minimum: split just above it instead (the axis
    // has spread, so something lies above).
    let mut at_min = 0;
    for k in 0..slice.len() {
        if slice[k].0[axis] <= value {
            slice.swap(at_min, k);
            at_min += 1;
        }
    }
    let above = slice[at_min..]
        .iter()
        .map(|(p, _)| p[axis])
        .fold(f64::INFINITY, f64::min);
    (at_min < slice.len() && above.is_finite()).then_some((axis, value, above, at_min))
}

/// What a search collects: points offered by slot and distance², and the
/// distance² past which nothing more is wanted.
trait Visitor {
    fn bound(&self) -> f64;
    fn offer(&mut self, slot: usize, d2: f64);
    /// Whether a box at `gap2` can hold a point the visitor would take:
    /// strictly inside the bound when only a nearer point can replace
    /// one held, so that equal points (a repeated one) are not all
    /// visited. The bound is widened by [`GAP_SLACK`].
    fn reaches(&self, gap2: f64) -> bool {
        gap2 <= self.bound() * GAP_SLACK
    }
}

impl Visitor for Best<'_> {
    fn bound(&self) -> f64 {
        self.worst
    }

    fn reaches(&self, gap2: f64) -> bool {
        gap2 < self.worst * GAP_SLACK
    }

    #[inline]
    fn offer(&mut self, slot: usize, d2: f64) {
        if d2 >= self.worst {
            return;
        }
        // Insertion from the back: the list is short, and most newcomers
        // land near its end.
        let items = &mut *self.items;
        let mut at = items.len();
        if at < self.k {
            items.push((d2, slot));
        } else {
            at -= 1;
        }
        while at > 0 && items[at - 1].0 > d2 {
            items[at] = items[at - 1];
            at -= 1;
        }
        items[at] = (d2, slot);
        if items.len() == self.k {
            self.worst = items[self.k - 1].0;
        }
    }
}

/// What [`KdTree::search_box`] collects: the points within `r2` of the
/// box `lo..hi`, at most `cap` of them.
struct BoxGather<'a, const D: usize> {
    lo: [f64; D],
    hi: [f64; D],
    r2: f64,
    cap: usize,
    around: &'a mut Vec<([f64; D], usize)>,
}

/// The single nearest slot within a bound that shrinks as points come.
struct Nearest {
    slot: Option<usize>,
    d2: f64,
}

impl Visitor for Nearest {
    fn bound(&self) -> f64 {
        self.d2
    }

    fn reaches(&self, gap2: f64) -> bool {
        let bound = self.d2 * GAP_SLACK;
        gap2 < bound || (self.slot.is_none() && gap2 <= bound)
    }

    fn offer(&mut self, slot: usize, d2: f64) {
        if d2 < self.d2 || (self.slot.is_none() && d2 <= self.d2) {
            self.slot = Some(slot);
            self.d2 = d2;
        }
    }
}

/// Every point within `r2`, up to `room` more of them: past that the
/// bound drops to −∞, which no box reaches.
struct Within<'a> {
    r2: f64,
    found: &'a mut Vec<usize>,
    room: usize,
}

impl Visitor for Within<'_> {
    fn bound(&self) -> f64 {
        self.r2
    }

    fn offer(&mut self, slot: usize, d2: f64) {
        if d2 <= self.r2 {
            if self.room == 0 {
                self.r2 = f64::NEG_INFINITY;
                return;
            }
            self.room -= 1;
            self.found.push(slot);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute<const D: usize>(points: &[[f64; D]], q: &[f64; D]) -> Vec<f64> {
        let mut d: Vec<f64> = points.iter().map(|p| distance2(p, q)).collect();
        d.sort_by(f64::total_cmp);
        d
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        /// Coordinates from a handful of values: many ties and duplicates,
        /// the cases where a median split has to move.
        #[test]
        fn ties_and_duplicates_match_brute_force(
            raw in proptest::collection::vec(proptest::array::uniform3(0u8..4), 1..200),
            q in proptest::array::uniform3(-1.0..4.0f64),
            k in 1usize..40,
            r in 0.0..3.0f64,
        ) {
            let points: Vec<[f64; 3]> = raw.iter().map(|p| p.map(f64::from)).collect();
            let tree = KdTree::new(&points);
            let want = brute(&points, &q);
            let got = tree.nearest(&q, k);
            prop_assert_eq!(got.len(), k.min(points.len()));
            for ((i, d2), w) in got.iter().zip(&want) {
                prop_assert!((d2 - w).abs() < 1e-12);
                prop_assert!((distance2(&points[*i], &q) - d2).abs() < 1e-12);
            }
            prop_assert!((tree.nearest_one(&q).1 - want[0]).abs() < 1e-12);
            match tree.nearest_within(&q, r * r) {
                Some((i, d2)) => {
                    prop_assert!((d2 - want[0]).abs() < 1e-12 && d2 <= r * r);
                    prop_assert!((distance2(&points[i], &q) - d2).abs() < 1e-12);
                }
                None => prop_assert!(want[0] > r * r),
            }
            let mut slots = Vec::new();
            tree.nearest_slots(&q, k, &mut slots);
            for (&(d2, slot), (i, e2)) in slots.iter().zip(&got) {
                prop_assert_eq!(d2, *e2);
                prop_assert_eq!(tree.point(slot), &points[tree.index(slot)]);
                prop_assert!((distance2(&points[*i], &q) - d2).abs() < 1e-12);
            }
            let mut inside = tree.within(&q, r * r);
            inside.sort_unstable();
            let expect: Vec<usize> = (0..points.len()).filter(|&i| distance2(&points[i], &q) <= r * r).collect();
            prop_assert_eq!(&inside, &expect);
            // At most `k` of them, by slot.
            let mut capped = Vec::new();
            let complete = tree.within_slots(&q, r * r, k, &mut capped);
            prop_assert_eq!(complete, expect.len() <= k);
            prop_assert!(capped.len() <= k);
            if complete {
                let mut got: Vec<usize> = capped.iter().map(|&s| tree.index(s)).collect();
                got.sort_unstable();
                prop_assert_eq!(got, expect);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        /// A dense patch with far points among it: the guess from one
        /// point is then too small or far too large for the next, and
        /// the fallback search must answer.
        #[test]
        fn every_points_nearest_match_brute_force(
            dense in proptest::collection::vec(proptest::array::uniform3(0u8..6), 1..300),
            far in proptest::collection::vec(proptest::array::uniform3(-50.0..50.0f64), 0..20),
            k in 1usize..40,
        ) {
            let mut points: Vec<[f64; 3]> = dense.iter().map(|p| p.map(|v| f64::from(v) * 1e-3)).collect();
            points.extend(&far);
            let tree = KdTree::new(&points);
            let mut next = 0;
            tree.for_each_nearest(k, |slot, found| {
                assert_eq!(slot, next);
                next += 1;
                let q = tree.point(slot);
                let want = brute(&points, q);
                let mut got: Vec<f64> = found.iter().map(|f| f.0).collect();
                got.sort_by(f64::total_cmp);
                assert_eq!(got, want[..k.min(points.len())]);
                let mut seen: Vec<usize> = found.iter().map(|f| f.1).collect();
                seen.sort_unstable();
                seen.dedup();
                assert_eq!(seen.len(), found.len());
                for &(d2, s) in found {
                    assert_eq!(d2, distance2(tree.point(s), q));
                }
            });
            prop_assert_eq!(next, points.len());
        }
    }

    /// A cloud of one repeated point gets leaves of at most `LEAF`, and a
    /// search offers a few leaves' worth, not the whole cloud (every
    /// search over such a cloud was quadratic before).
    #[test]
    fn a_repeated_point_is_searched_leaf_by_leaf() {
        let same = vec![[0.25, -1.0, 3.0]; 20_000];
        let tree = KdTree::new(&same);
        for node in &tree.nodes {
            if let Node::Leaf { start, end } = node {
                assert!(end - start <= LEAF);
            }
        }
        let mut held = Vec::new();
        let mut best = Best {
            k: 20,
            items: &mut held,
            worst: f64::INFINITY,
        };
        let mut offers = 0;
        struct Counting<'a, 'b>(&'a mut Best<'b>, &'a mut usize);
        impl Visitor for Counting<'_, '_> {
            fn bound(&self) -> f64 {
                self.0.bound()
            }
            fn offer(&mut self, slot: usize, d2: f64) {
                *self.1 += 1;
                self.0.offer(slot, d2);
            }
            fn reaches(&self, gap2: f64) -> bool {
                self.0.reaches(gap2)
            }
        }
        tree.search(
            0,
            &same[0],
            &mut Counting(&mut best, &mut offers),
            0.0,
            &mut [0.0; 3],
        );
        assert_eq!(held.len(), 20);
        assert!(offers <= 4 * LEAF, "{offers} points offered");
        let mut one = Nearest {
            slot: None,
            d2: 1.0,
        };
        tree.search(0, &same[7], &mut one, 0.0, &mut [0.0; 3]);
        assert_eq!(one.d2, 0.0);
        let mut calls = 0;
        tree.for_each_nearest(20, |_, found| {
            calls += 1;
            assert!(found.len() == 20 && found.iter().all(|f| f.0 == 0.0));
        });
        assert_eq!(calls, same.len());
    }

    #[test]
    fn one_point_repeated_and_high_dimensions() {
        let same = vec![[0.5; 3]; 1000];
        let tree = KdTree::new(&same);
        assert_eq!(tree.nearest(&[0.0; 3], 10).len(), 10);
        assert_eq!(tree.within(&[0.5; 3], 0.0).len(), 1000);
        let wide: Vec<[f64; 33]> = (0..300)
            .map(|i| core::array::from_fn(|k| f64::from((i * 7 + k as i32 * 3) % 11)))
            .collect();
        let t = KdTree::new(&wide);
        for q in wide.iter().step_by(17) {
            assert_eq!(t.nearest_one(q).1, 0.0);
        }
    }
}
