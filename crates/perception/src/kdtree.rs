//! A static k-d tree over points of `D` coordinates: median splits on the
//! axis of widest spread, leaves of at most [`LEAF`] points stored
//! contiguously, and queries that visit the nearer side first and skip a
//! side once its slab lies beyond the current search radius.
//!
//! Ours rather than a crate's because the k-nearest query is what normals,
//! outlier removal and FPFH pay for, and the crate measured first (kiddo
//! 5.3) took 15–18 µs per 20-nearest query on a depth cloud of 300 000
//! points (docs/performance.md); this one is checked against brute force
//! by the property tests of `tree.rs` and `features.rs`.

/// Most points in a leaf.
const LEAF: usize = 16;

#[derive(Debug, Clone, Copy)]
enum Node {
    /// Points `start..end` of the reordered arrays.
    Leaf { start: usize, end: usize },
    /// Points with `coordinate[axis] < value` on the left.
    Split {
        axis: usize,
        value: f64,
        left: usize,
        right: usize,
    },
}

/// The tree. Built by [`KdTree::new`] from at least one finite point.
#[derive(Debug, Clone)]
pub(crate) struct KdTree<const D: usize> {
    /// The points, reordered so that each leaf's are contiguous.
    points: Vec<[f64; D]>,
    /// The caller's index of each reordered point.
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

/// The `k` best `(distance², index)` so far, sorted ascending.
struct Best {
    k: usize,
    items: Vec<(f64, usize)>,
}

impl Best {
    fn worst(&self) -> f64 {
        if self.items.len() < self.k {
            f64::INFINITY
        } else {
            self.items[self.items.len() - 1].0
        }
    }

    fn offer(&mut self, d2: f64, i: usize) {
        if d2 >= self.worst() {
            return;
        }
        let at = self.items.partition_point(|&(d, _)| d <= d2);
        if self.items.len() == self.k {
            self.items.pop();
        }
        self.items.insert(at, (d2, i));
    }
}

impl<const D: usize> KdTree<D> {
    /// A tree over `points` (finite, non-empty: the callers check).
    pub(crate) fn new(points: &[[f64; D]]) -> Self {
        let mut order: Vec<usize> = (0..points.len()).collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 1);
        // Explicit stack of (slot in `nodes`, start, end): no recursion.
        nodes.push(Node::Leaf {
            start: 0,
            end: points.len(),
        });
        let mut stack = vec![(0usize, 0usize, points.len())];
        while let Some((slot, start, end)) = stack.pop() {
            if end - start <= LEAF {
                nodes[slot] = Node::Leaf { start, end };
                continue;
            }
            let slice = &mut order[start..end];
            let mut lo = [f64::INFINITY; D];
            let mut hi = [f64::NEG_INFINITY; D];
            for &i in slice.iter() {
                for k in 0..D {
                    lo[k] = lo[k].min(points[i][k]);
                    hi[k] = hi[k].max(points[i][k]);
                }
            }
            let axis = (0..D)
                .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
                .unwrap_or(0);
            if hi[axis] <= lo[axis] {
                // All points equal: one leaf, however many.
                nodes[slot] = Node::Leaf { start, end };
                continue;
            }
            let mid = slice.len() / 2;
            slice.select_nth_unstable_by(mid, |&a, &b| points[a][axis].total_cmp(&points[b][axis]));
            let value = points[slice[mid]][axis];
            // Everything left of `mid` is ≤ value; move the equal ones right
            // of the split so that `< value` goes left exactly.
            let mut split = 0;
            for j in 0..mid {
                if points[slice[j]][axis] < value {
                    slice.swap(split, j);
                    split += 1;
                }
            }
            if split == 0 {
                // The median is the minimum: split just above it instead.
                let mut j = 0;
                for k in 0..slice.len() {
                    if points[slice[k]][axis] <= value {
                        slice.swap(j, k);
                        j += 1;
                    }
                }
                let above = slice[j..]
                    .iter()
                    .map(|&i| points[i][axis])
                    .fold(f64::INFINITY, f64::min);
                if j == slice.len() || !above.is_finite() {
                    nodes[slot] = Node::Leaf { start, end };
                    continue;
                }
                split = j;
                let (left, right) = (nodes.len(), nodes.len() + 1);
                nodes.push(Node::Leaf { start, end: start });
                nodes.push(Node::Leaf { start, end: start });
                nodes[slot] = Node::Split {
                    axis,
                    value: above,
                    left,
                    right,
                };
                stack.push((left, start, start + split));
                stack.push((right, start + split, end));
                continue;
            }
            let (left, right) = (nodes.len(), nodes.len() + 1);
            nodes.push(Node::Leaf { start, end: start });
            nodes.push(Node::Leaf { start, end: start });
            nodes[slot] = Node::Split {
                axis,
                value,
                left,
                right,
            };
            stack.push((left, start, start + split));
            stack.push((right, start + split, end));
        }
        let reordered = order.iter().map(|&i| points[i]).collect();
        Self {
            points: reordered,
            index: order,
            nodes,
        }
    }

    /// The `k` nearest points as `(index, distance²)`, nearest first.
    pub(crate) fn nearest(&self, q: &[f64; D], k: usize) -> Vec<(usize, f64)> {
        if k == 0 {
            return Vec::new();
        }
        let mut best = Best {
            k,
            items: Vec::with_capacity(k.min(self.points.len()) + 1),
        };
        self.walk(q, &mut best);
        best.items
            .into_iter()
            .map(|(d2, j)| (self.index[j], d2))
            .collect()
    }

    /// The nearest point as `(index, distance²)`.
    pub(crate) fn nearest_one(&self, q: &[f64; D]) -> (usize, f64) {
        let mut one = Nearest((usize::MAX, f64::INFINITY));
        self.walk(q, &mut one);
        let (j, d2) = one.0;
        (self.index.get(j).copied().unwrap_or(0), d2)
    }

    /// Indices of the points within `r2` (distance²) of `q`, in no order.
    pub(crate) fn within(&self, q: &[f64; D], r2: f64) -> Vec<usize> {
        let mut inside = Within {
            r2,
            found: Vec::new(),
        };
        self.walk(q, &mut inside);
        inside.found.into_iter().map(|j| self.index[j]).collect()
    }

    /// Offers `visitor` every point of the leaves whose slab can hold
    /// points within its current bound of `q`, nearer side first; each
    /// node is visited at most once.
    fn walk(&self, q: &[f64; D], visitor: &mut impl Visitor) {
        // Depth is about log2(n / LEAF) plus a few: a small stack.
        let mut stack: Vec<(usize, f64)> = Vec::with_capacity(64);
        stack.push((0, 0.0));
        while let Some((node, gap2)) = stack.pop() {
            if gap2 > visitor.bound() {
                continue;
            }
            match self.nodes[node] {
                Node::Leaf { start, end } => {
                    for j in start..end {
                        visitor.offer(j, distance2(&self.points[j], q));
                    }
                }
                Node::Split {
                    axis,
                    value,
                    left,
                    right,
                } => {
                    let d = q[axis] - value;
                    let (near, far) = if d < 0.0 {
                        (left, right)
                    } else {
                        (right, left)
                    };
                    // Far side first on the stack, so the near side pops first.
                    stack.push((far, gap2.max(d * d)));
                    stack.push((near, gap2));
                }
            }
        }
    }
}

/// What a search collects: points offered by reordered index and
/// distance², and the distance² past which nothing more is wanted.
trait Visitor {
    fn bound(&self) -> f64;
    fn offer(&mut self, j: usize, d2: f64);
}

impl Visitor for Best {
    fn bound(&self) -> f64 {
        self.worst()
    }

    fn offer(&mut self, j: usize, d2: f64) {
        Best::offer(self, d2, j);
    }
}

/// The single nearest `(reordered index, distance²)`.
struct Nearest((usize, f64));

impl Visitor for Nearest {
    fn bound(&self) -> f64 {
        self.0.1
    }

    fn offer(&mut self, j: usize, d2: f64) {
        if d2 < self.0.1 {
            self.0 = (j, d2);
        }
    }
}

/// Every point within `r2`.
struct Within {
    r2: f64,
    found: Vec<usize>,
}

impl Visitor for Within {
    fn bound(&self) -> f64 {
        self.r2
    }

    fn offer(&mut self, j: usize, d2: f64) {
        if d2 <= self.r2 {
            self.found.push(j);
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
            let mut inside = tree.within(&q, r * r);
            inside.sort_unstable();
            let expect: Vec<usize> = (0..points.len()).filter(|&i| distance2(&points[i], &q) <= r * r).collect();
            prop_assert_eq!(inside, expect);
        }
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
