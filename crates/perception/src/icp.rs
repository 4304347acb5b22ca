//! Iterative closest point: Eq. (23) of the soft-hand paper
//! (point to point, `min Σ |R x_new + T − x_acc|²`, solved each iteration
//! in closed form by SVD) and its point-to-plane form (the distance along
//! the target's normal, linearised in the rotation), with correspondences
//! gated by distance and a report of how it ended.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::neighbours::Neighbours;
use crate::rigid::rigid_fit;
use core::cell::OnceCell;
use phalanx_math::na::{
    Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6,
};

/// What each iteration minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IcpMetric {
    /// Eq. (23) of the soft-hand paper: squared distances between matched points.
    PointToPoint,
    /// Squared distances along the target's normals (the target needs
    /// normals); converges in fewer iterations on smooth surfaces.
    PointToPlane,
}

/// ICP settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Icp {
    /// The error minimised.
    pub metric: IcpMetric,
    /// Pairs farther apart than this (m) are not matched.
    pub max_distance: f64,
    /// Most iterations.
    pub max_iterations: usize,
    /// Converged when an iteration moves the cloud by less than this (m,
    /// and rad for the rotation).
    pub tolerance: f64,
    /// Converged, too, when the inlier RMSE changes by less than this (m)
    /// from one iteration to the next: on noisy clouds a few matches can
    /// flip back and forth for ever, each flip a step above `tolerance`,
    /// with nothing left to gain. Zero turns the test off.
    pub rmse_change: f64,
    /// Pairs whose normals (the source's turned by the pose) differ by
    /// more than this angle (rad) are not matched: the front of an object
    /// seen by one camera is not its back seen by the other. Needs
    /// normals on both clouds; `None` matches whatever is nearest.
    pub max_normal_angle: Option<f64>,
    /// Weigh each point-to-plane pair by Tukey's biweight of its distance
    /// against the gate, `(1 − (d / gate)²)²`, so that a pair near the
    /// gate, more likely a wrong match, pulls little; off, every pair
    /// weighs the same (plain ICP).
    pub tukey: bool,
    /// The check a settled registration must pass to be
    /// [`IcpStatus::Converged`]: at least this share of the source points
    /// matched within the gate (a settled fit below it is
    /// [`IcpStatus::LowFitness`]).
    pub min_fitness: f64,
}

impl Default for Icp {
    /// Point to point, 2 cm gate, 50 iterations, 1e-7 tolerance, settled
    /// when the RMSE moves by less than 1 µm, every nearest point matched
    /// with the same weight, converged when at least 10 % of the source is
    /// matched.
    fn default() -> Self {
        Self {
            metric: IcpMetric::PointToPoint,
            max_distance: 0.02,
            max_iterations: 50,
            tolerance: 1e-7,
            rmse_change: 1e-6,
            max_normal_angle: None,
            tukey: false,
            min_fitness: 0.1,
        }
    }
}

/// How ICP ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IcpStatus {
    /// It settled (the last step was below the tolerance, or the RMSE
    /// changed by less than [`Icp::rmse_change`]) with a fitness of at
    /// least [`Icp::min_fitness`].
    Converged,
    /// It settled, but on too few matches to be trusted: the fitness is
    /// below [`Icp::min_fitness`].
    LowFitness,
    /// The iteration cap came first.
    MaxIterations,
    /// Fewer than three (six for point to plane) pairs were within the gate.
    TooFewCorrespondences,
}

/// The result of [`Icp::register`].
#[derive(Debug, Clone, PartialEq)]
pub struct IcpReport {
    /// The pose taking the source onto the target.
    pub pose: Isometry3<f64>,
    /// Share of source points matched within the gate at the end.
    pub fitness: f64,
    /// RMS distance of those matches, m.
    pub inlier_rmse: f64,
    /// Share of target points some source point is matched to at the end:
    /// how much of the target the source covers.
    pub overlap: f64,
    /// Iterations run.
    pub iterations: usize,
    /// How it ended.
    pub status: IcpStatus,
    /// Inlier RMSE before each iteration, then at the end, m.
    pub history: Vec<f64>,
}

impl Icp {
    /// Aligns `source` onto `target` from `initial`.
    ///
    /// ```
    /// use phalanx_math::na::{Isometry3, Point3, Vector3};
    /// use phalanx_perception::{Icp, IcpStatus, PointCloud};
    ///
    /// // A curved sheet, and the same sheet moved by 4 mm and 2°.
    /// let sheet: Vec<Point3<f64>> = (0..900)
    ///     .map(|i| {
    ///         let (x, y) = (0.005 * (i % 30) as f64, 0.005 * (i / 30) as f64);
    ///         Point3::new(x, y, 0.2 * x * x + 0.1 * y * y)
    ///     })
    ///     .collect();
    /// let (target, _) = PointCloud::from_points(sheet);
    /// let moved = Isometry3::new(Vector3::new(0.004, -0.002, 0.001), Vector3::z() * 2f64.to_radians());
    /// let source = target.transform(&moved.inverse());
    /// let r = Icp::default().register(&source, &target, &Isometry3::identity())?;
    /// assert_eq!(r.status, IcpStatus::Converged);
    /// assert!((r.pose.translation.vector - moved.translation.vector).norm() < 1e-4);
    /// # Ok::<(), phalanx_perception::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for bad settings or a non-finite initial
    /// pose; [`Error::TooFewPoints`] for an empty cloud;
    /// [`Error::InvalidParameter`] for point to plane on a target without
    /// normals.
    pub fn register(
        &self,
        source: &PointCloud,
        target: &PointCloud,
        initial: &Isometry3<f64>,
    ) -> Result<IcpReport> {
        self.check(source, target, initial)?;
        self.run(&Matcher::new(target)?, source, initial)
    }

    /// As [`Icp::register`], onto the target `matcher` was built for: the
    /// stages of a coarse-to-fine registration share its lists.
    pub(crate) fn register_on(
        &self,
        matcher: &Matcher<'_>,
        source: &PointCloud,
        initial: &Isometry3<f64>,
    ) -> Result<IcpReport> {
        self.check(source, matcher.cloud, initial)?;
        self.run(matcher, source, initial)
    }

    /// The errors of [`Icp::register`].
    fn check(
        &self,
        source: &PointCloud,
        target: &PointCloud,
        initial: &Isometry3<f64>,
    ) -> Result<()> {
        phalanx_math::check::positive("max_distance", self.max_distance)?;
        phalanx_math::check::positive("tolerance", self.tolerance)?;
        phalanx_math::check::non_negative("rmse_change", self.rmse_change)?;
        phalanx_math::check::in_range(
            "min_fitness",
            self.min_fitness,
            (0.0, 1.0),
            "a share of the source, in [0, 1]",
        )?;
        if let Some(angle) = self.max_normal_angle {
            phalanx_math::check::in_range(
                "max_normal_angle",
                angle,
                (0.0, core::f64::consts::PI),
                "an angle in [0, π] rad",
            )?;
            if source.normals().is_none() || target.normals().is_none() {
                return Err(Error::InvalidParameter {
                    name: "max_normal_angle",
                    value: angle,
                    reason: "matching by normals needs normals on both clouds",
                });
            }
        }
        let q = initial.rotation.as_ref();
        phalanx_math::check::all_finite(
            "initial",
            initial
                .translation
                .vector
                .iter()
                .chain([&q.w, &q.i, &q.j, &q.k]),
        )?;
        if source.is_empty() || target.is_empty() {
            return Err(Error::TooFewPoints {
                what: "ICP",
                needed: 1,
                got: 0,
            });
        }
        if self.metric == IcpMetric::PointToPlane && target.normals().is_none() {
            return Err(Error::InvalidParameter {
                name: "target",
                value: 0.0,
                reason: "point-to-plane ICP needs target normals (PointCloud::estimate_normals)",
            });
        }
        crate::check_iterations("max_iterations", self.max_iterations)?;
        Ok(())
    }

    /// The iterations, on settings and clouds [`Icp::check`] accepted.
    fn run(
        &self,
        matcher: &Matcher<'_>,
        source: &PointCloud,
        initial: &Isometry3<f64>,
    ) -> Result<IcpReport> {
        let normals = match self.metric {
            IcpMetric::PointToPoint => None,
            IcpMetric::PointToPlane => matcher.cloud.normals(),
        };
        let mut pose = *initial;
        let mut history = Vec::with_capacity(self.max_iterations.min(1000) + 1);
        let mut status = IcpStatus::MaxIterations;
        let mut iterations = 0;
        let needed = if normals.is_some() { 6 } else { 3 };
        let mut last = Track::new(source.len());
        let agree = self.max_normal_angle.map(f64::cos);
        let pairs_at = |pose: &Isometry3<f64>, last: &mut Track, call: usize| {
            let mut pairs = matcher.match_points(source, pose, self.max_distance, last, call);
            if let (Some(cos), Some(sn), Some(tn)) =
                (agree, source.normals(), matcher.cloud.normals())
            {
                pairs.retain(|p| (pose.rotation * sn[p.source]).dot(&tn[p.target]) >= cos);
            }
            pairs
        };
        for call in 0..self.max_iterations {
            let pairs = pairs_at(&pose, &mut last, call);
            history.push(rmse(&pairs));
            if pairs.len() < needed {
                status = IcpStatus::TooFewCorrespondences;
                break;
            }
            if let [.., before, now] = history[..]
                && (now - before).abs() < self.rmse_change
            {
                status = IcpStatus::Converged;
                break;
            }
            iterations += 1;
            let step = match normals {
                // Eq. (23) in closed form.
                None => rigid_fit(pairs.iter().map(|p| (&p.moved, &p.at))),
                Some(n) => point_to_plane_step(&pairs, n, self.tukey.then_some(self.max_distance)),
            };
            let Some(step) = step else {
                status = IcpStatus::TooFewCorrespondences;
                break;
            };
            pose = step * pose;
            if step.translation.vector.norm() < self.tolerance
                && step.rotation.angle() < self.tolerance
            {
                status = IcpStatus::Converged;
                break;
            }
        }
        let pairs = pairs_at(&pose, &mut last, history.len());
        history.push(rmse(&pairs));
        let fit = Fit::of(&pairs, source.len(), matcher.cloud.len());
        if status == IcpStatus::Converged && fit.fitness < self.min_fitness {
            status = IcpStatus::LowFitness;
        }
        Ok(IcpReport {
            pose,
            fitness: fit.fitness,
            inlier_rmse: fit.inlier_rmse,
            overlap: fit.overlap,
            iterations,
            status,
            history,
        })
    }

    /// How well `source` at `pose` fits the target of `matcher`, under
    /// this gate and normal rule, without moving it.
    pub(crate) fn measure_on(
        &self,
        matcher: &Matcher<'_>,
        source: &PointCloud,
        pose: &Isometry3<f64>,
    ) -> Fit {
        let pairs = self.pairs_once(matcher, source, pose);
        Fit::of(&pairs, source.len(), matcher.cloud.len())
    }

    /// The mean over the source points of the squared distance along the
    /// target's normal to its match, an unmatched point counting the gate
    /// squared: what point-to-plane ICP at this gate lowers. Needs target
    /// normals (`None` without).
    pub(crate) fn plane_cost_on(
        &self,
        matcher: &Matcher<'_>,
        source: &PointCloud,
        pose: &Isometry3<f64>,
    ) -> Option<f64> {
        let normals = matcher.cloud.normals()?;
        let pairs = self.pairs_once(matcher, source, pose);
        let cut = self.max_distance * self.max_distance;
        let matched: f64 = pairs
            .iter()
            .map(|p| (p.moved - p.at).dot(&normals[p.target]).powi(2).min(cut))
            .sum();
        let unmatched = (source.len() - pairs.len()) as f64 * cut;
        Some((matched + unmatched) / source.len().max(1) as f64)
    }

    fn pairs_once(
        &self,
        matcher: &Matcher<'_>,
        source: &PointCloud,
        pose: &Isometry3<f64>,
    ) -> Vec<Pair> {
        let mut track = Track::new(source.len());
        let mut pairs = matcher.match_points(source, pose, self.max_distance, &mut track, 0);
        if let (Some(angle), Some(sn), Some(tn)) = (
            self.max_normal_angle,
            source.normals(),
            matcher.cloud.normals(),
        ) {
            let cos = angle.cos();
            pairs.retain(|p| (pose.rotation * sn[p.source]).dot(&tn[p.target]) >= cos);
        }
        pairs
    }
}

/// How many of each target point's nearest target points [`Matcher`]
/// keeps.
const NEIGHBOURS: usize = 8;

/// The first matching pass (counted from 0) of an ICP run that uses the
/// lists of [`Matcher`]: building them costs as much as several passes
/// save, so a run that settles within a few iterations (a polish) never
/// builds them, and one that goes on has them for all its later passes.
const LISTS_FROM_CALL: usize = 4;

/// Most hops of [`Matcher`]'s walk on the lists before it asks the tree.
const WALK_HOPS: usize = 8;

/// How far a point matched far from the surface may move before its kept
/// slots no longer answer, as a share of its match's distance: they are
/// those within `1 + 2 × AROUND_SLACK` times that distance.
const AROUND_SLACK: f64 = 0.125;

/// Most slots kept around one point; more, and it asks the tree instead.
const AROUND_MOST: usize = 96;

/// Most slots kept in all, on average per source point: the memory of the
/// kept slots stays that of a few copies of the source.
const AROUND_PER_POINT: usize = 16;

/// Relative margin of the tests that prove a shortcut's answer exact,
/// against rounding.
const MARGIN: f64 = 1.0 + 1e-9;

/// How far, as a multiple of the gate, [`Matcher`] looks around a point
/// with no match: that far is then known to be clear of target points,
/// so the point needs no search again until it has moved the difference.
const CLEAR_REACH: f64 = 2.0;

/// What the last matching learned about one source point.
#[derive(Debug, Clone, Copy)]
enum Seen {
    /// Nothing yet.
    Nothing,
    /// Its nearest target point was this one, within the gate.
    Matched(usize),
    /// Its nearest target point was `matched`, within the gate but far
    /// from the surface (past its edge, or before the cloud has come
    /// close): every target point within `radius` of `centre` is one of
    /// the `len` slots from `start` of [`Slots::now`].
    Around {
        matched: usize,
        centre: Point3<f64>,
        radius: f64,
        start: usize,
        len: usize,
    },
    /// No target point lay within `radius` of `at` (farther than the gate).
    Clear { at: Point3<f64>, radius: f64 },
}

/// What the last matching of one ICP run learned about each source point,
/// for the next.
pub(crate) struct Track {
    seen: Vec<Seen>,
    slots: Slots,
    /// The pose of the last matching.
    pose: Option<Isometry3<f64>>,
}

/// The target slots kept around points matched far from the surface.
struct Slots {
    /// Those [`Seen::Around`] points into.
    now: Vec<usize>,
    /// Where this matching writes them for the next.
    next: Vec<usize>,
    /// Most new ones a matching writes: [`AROUND_PER_POINT`] per source
    /// point.
    budget: usize,
}

impl Track {
    /// Nothing known yet of `points` source points.
    pub(crate) fn new(points: usize) -> Self {
        Self {
            seen: vec![Seen::Nothing; points],
            slots: Slots {
                now: Vec::new(),
                next: Vec::new(),
                budget: points.saturating_mul(AROUND_PER_POINT),
            },
            pose: None,
        }
    }
}

/// Finds each source point's nearest target point within the gate,
/// iteration after iteration. The cloud moves little from one iteration
/// to the next, so the new match is almost always among the last match's
/// nearest target points, and a point that had none within the gate still
/// has none; each is taken as such when that is provably exact, and the
/// tree searches otherwise.
pub(crate) struct Matcher<'a> {
    cloud: &'a PointCloud,
    tree: Neighbours,
    /// Built when first asked for: an ICP that settles at once, as a
    /// polish often does, never pays for them.
    lists: OnceCell<Lists>,
}

/// Each target point's `per_point` nearest target points.
struct Lists {
    /// `per_point` entries per target point, itself among them.
    near: Vec<usize>,
    /// For each target point, the distance within which its list holds
    /// every target point (infinite when the list holds them all).
    reach: Vec<f64>,
    per_point: usize,
}

impl Lists {
    fn new(tree: &Neighbours) -> Self {
        let kd = tree.kd();
        let n = tree.len();
        let per_point = NEIGHBOURS.min(n);
        let mut near = vec![0; n * per_point];
        let mut reach = vec![f64::INFINITY; n];
        kd.for_each_nearest(per_point, |slot, found| {
            let i = kd.index(slot);
            for (to, &(_, s)) in near[i * per_point..].iter_mut().zip(found) {
                *to = kd.index(s);
            }
            if per_point < n {
                reach[i] = found.iter().map(|f| f.0).fold(0.0, f64::max).sqrt();
            }
        });
        Self {
            near,
            reach,
            per_point,
        }
    }

    /// The list of target point `j`.
    fn of(&self, j: usize) -> &[usize] {
        &self.near[j * self.per_point..(j + 1) * self.per_point]
    }
}

impl<'a> Matcher<'a> {
    /// The tree of `target`.
    ///
    /// # Errors
    ///
    /// [`Error::TooFewPoints`] for an empty cloud.
    pub(crate) fn new(target: &'a PointCloud) -> Result<Self> {
        Ok(Self {
            cloud: target,
            tree: Neighbours::new(target.points())?,
            lists: OnceCell::new(),
        })
    }

    /// The pairs of the source points with a target point within the gate
    /// `max_distance`; `track` holds what the last call with this gate
    /// learned about each source point, and is updated.
    /// `call` counts this run's passes from 0: the lists are used from
    /// [`LISTS_FROM_CALL`] on.
    fn match_points(
        &self,
        source: &PointCloud,
        pose: &Isometry3<f64>,
        max_distance: f64,
        track: &mut Track,
        call: usize,
    ) -> Vec<Pair> {
        let lists =
            (call >= LISTS_FROM_CALL).then(|| self.lists.get_or_init(|| Lists::new(&self.tree)));
        let before = track.pose.replace(*pose);
        let Track { seen, slots, .. } = track;
        slots.next.clear();
        let pairs = source
            .points()
            .iter()
            .zip(seen.iter_mut())
            .enumerate()
            .filter_map(|(i, (p, seen))| {
                let q = pose * p;
                let moved = before.map_or(f64::INFINITY, |b| (q - b * p).norm());
                *seen = self.see(&q, moved, *seen, max_distance, lists, slots);
                let (Seen::Matched(j) | Seen::Around { matched: j, .. }) = *seen else {
                    return None;
                };
                Some(Pair {
                    source: i,
                    moved: q,
                    target: j,
                    at: self.cloud.points()[j],
                })
            })
            .collect();
        core::mem::swap(&mut slots.now, &mut slots.next);
        pairs
    }

    /// What is now true of the point `q`, which `moved` since the last
    /// matching, given what was; a [`Seen::Around`] writes its slots to
    /// [`Slots::next`].
    ///
    /// From a match `j`, a walk on the lists: to the nearest of `j`'s
    /// list, then of that one's, until a point `at` at distance `b` is the
    /// nearest of its own list. Any target point off that list lies at
    /// least `reach(at)` from `at`, so at least `reach(at) − b` from `q`;
    /// when that exceeds `b`, `at` is the nearest of all. Otherwise `b`
    /// bounds the tree's search. The nearest of the slots kept around a
    /// `centre`, at `m`, is the nearest of all while `m + |q − centre|`
    /// stays within their `radius`: a nearer point would lie inside it.
    /// A clear ball of `radius` around `at` still holds no target point
    /// within the gate of `q` while `|q − at| + gate < radius`. Rounding
    /// is covered by a hair of margin on each test.
    fn see(
        &self,
        q: &Point3<f64>,
        moved: f64,
        was: Seen,
        max_distance: f64,
        lists: Option<&Lists>,
        slots: &mut Slots,
    ) -> Seen {
        let target = self.cloud.points();
        let kd = self.tree.kd();
        let mut bound = CLEAR_REACH * max_distance;
        let mut from = None;
        match was {
            Seen::Nothing => {}
            Seen::Clear { at, radius } => {
                if ((q - at).norm() + max_distance) * MARGIN < radius {
                    return was;
                }
            }
            Seen::Around {
                centre,
                radius,
                start,
                len,
                ..
            } => {
                let kept = &slots.now[start..start + len];
                let (mut best, mut at) = (f64::INFINITY, kept[0]);
                for &slot in kept {
                    let d2 = distance2(q, kd.point(slot));
                    if d2 < best {
                        (best, at) = (d2, slot);
                    }
                }
                let best = best.sqrt();
                if (best + (q - centre).norm()) * MARGIN <= radius {
                    if best > max_distance {
                        return Seen::Clear {
                            at: *q,
                            radius: best,
                        };
                    }
                    let start = slots.next.len();
                    slots.next.extend_from_slice(kept);
                    return Seen::Around {
                        matched: kd.index(at),
                        centre,
                        radius,
                        start,
                        len,
                    };
                }
                bound = bound.min(best * MARGIN);
                from = Some(kd.index(at));
            }
            Seen::Matched(j) => from = Some(j),
        }
        if let (Some(j), Some(lists)) = (from, lists) {
            let (mut at, mut best) = (j, (q - target[j]).norm_squared());
            // Each hop is to a strictly nearer point, so the walk ends;
            // the count bounds it on a cloud with long chains.
            for _ in 0..WALK_HOPS {
                let here = at;
                for &i in lists.of(here) {
                    let d2 = (q - target[i]).norm_squared();
                    if d2 < best {
                        (best, at) = (d2, i);
                    }
                }
                if at == here {
                    let b = best.sqrt();
                    if 2.0 * b * MARGIN < lists.reach[at] {
                        return judge(q, at, b, max_distance);
                    }
                    break;
                }
            }
            bound = bound.min(best.sqrt() * MARGIN);
        } else if let Some(j) = from {
            bound = bound.min((q - target[j]).norm() * MARGIN);
        }
        let found = self.search(q, bound, max_distance);
        match found {
            // A far match in a long run, with the cloud settling: the
            // slots around it answer the next passes while it moves less
            // than the slack.
            Seen::Matched(j) if lists.is_some() && slots.next.len() < slots.budget => {
                let d = (q - target[j]).norm();
                if moved >= AROUND_SLACK * d {
                    return found;
                }
                let radius = d * (1.0 + 2.0 * AROUND_SLACK);
                let start = slots.next.len();
                let next = &mut slots.next;
                if self.tree.within_slots(q, radius, AROUND_MOST, next) && next.len() > start {
                    Seen::Around {
                        matched: j,
                        centre: *q,
                        radius,
                        start,
                        len: next.len() - start,
                    }
                } else {
                    next.truncate(start);
                    found
                }
            }
            _ => found,
        }
    }

    /// The nearest target point within `bound` of `q`, judged against the
    /// gate.
    fn search(&self, q: &Point3<f64>, bound: f64, max_distance: f64) -> Seen {
        match self.tree.nearest_within(q, bound) {
            Some((j, d)) => judge(q, j, d, max_distance),
            None => Seen::Clear {
                at: *q,
                radius: bound,
            },
        }
    }
}

/// Squared distance from `q` to the point `p` of the tree.
fn distance2(q: &Point3<f64>, p: &[f64; 3]) -> f64 {
    (q.x - p[0]).powi(2) + (q.y - p[1]).powi(2) + (q.z - p[2]).powi(2)
}

/// `j`, the nearest target point to `q` at `distance`, as a match within
/// the gate `max_distance` or a clear ball.
fn judge(q: &Point3<f64>, j: usize, distance: f64, max_distance: f64) -> Seen {
    if distance <= max_distance {
        Seen::Matched(j)
    } else {
        Seen::Clear {
            at: *q,
            radius: distance,
        }
    }
}

/// Fitness, inlier RMSE and overlap of a set of pairs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fit {
    /// Share of the source matched.
    pub(crate) fitness: f64,
    /// RMS distance of the matches, m.
    pub(crate) inlier_rmse: f64,
    /// Share of the target matched to.
    pub(crate) overlap: f64,
}

impl Fit {
    fn of(pairs: &[Pair], sources: usize, targets: usize) -> Self {
        let mut covered = vec![false; targets];
        for p in pairs {
            covered[p.target] = true;
        }
        let reached = covered.iter().filter(|&&c| c).count();
        Self {
            fitness: pairs.len() as f64 / sources.max(1) as f64,
            inlier_rmse: rmse(pairs),
            overlap: reached as f64 / targets.max(1) as f64,
        }
    }
}

/// A source point matched to a target point.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pair {
    /// The source point's index.
    pub(crate) source: usize,
    /// The source point moved by the pose.
    pub(crate) moved: Point3<f64>,
    /// The target point's index.
    pub(crate) target: usize,
    /// The target point.
    pub(crate) at: Point3<f64>,
}

fn rmse(pairs: &[Pair]) -> f64 {
    if pairs.is_empty() {
        return 0.0;
    }
    (pairs
        .iter()
        .map(|p| (p.moved - p.at).norm_squared())
        .sum::<f64>()
        / pairs.len() as f64)
        .sqrt()
}

/// One linearised point-to-plane step: minimise
/// `Σ w ((p + ω×p + t − q)·n)²`, with `w` Tukey's biweight of each pair's
/// distance against `tukey_gate` when given, `(1 − (|p − q| / gate)²)²`,
/// and 1 otherwise.
fn point_to_plane_step(
    pairs: &[Pair],
    normals: &[Vector3<f64>],
    tukey_gate: Option<f64>,
) -> Option<Isometry3<f64>> {
    let mut a = Matrix6::zeros();
    let mut b = Vector6::zeros();
    for Pair {
        moved: p,
        target: j,
        at: q,
        ..
    } in pairs
    {
        let n = normals[*j];
        let c = p.coords.cross(&n);
        let row = Vector6::new(c.x, c.y, c.z, n.x, n.y, n.z);
        let r = (p - q).dot(&n);
        let w = tukey_gate.map_or(1.0, |g| {
            (1.0 - (p - q).norm_squared() / (g * g)).max(0.0).powi(2)
        });
        a += w * row * row.transpose();
        b -= w * row * r;
    }
    let x = a.cholesky()?.solve(&b);
    let rotation = UnitQuaternion::from_scaled_axis(Vector3::new(x[0], x[1], x[2]));
    x.iter()
        .all(|v| v.is_finite())
        .then(|| Isometry3::from_parts(Translation3::new(x[3], x[4], x[5]), rotation))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// The distance from `q` to the nearest point of `cloud`, by brute force.
    fn brute_nearest(cloud: &PointCloud, q: &Point3<f64>) -> f64 {
        cloud
            .points()
            .iter()
            .map(|t| (q - t).norm())
            .fold(f64::INFINITY, f64::min)
    }

    /// A bumpy surface patch: no sliding direction, so ICP can lock.
    fn patch() -> PointCloud {
        let mut points = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let (x, y) = (f64::from(i) * 0.005, f64::from(j) * 0.005);
                points.push(Point3::new(
                    x,
                    y,
                    0.02 * (20.0 * x).sin() * (15.0 * y).cos(),
                ));
            }
        }
        PointCloud::from_points(points).0
    }

    #[test]
    fn both_metrics_undo_a_small_motion() {
        let target = patch()
            .estimate_normals(10, &Point3::new(0.1, 0.1, 1.0))
            .unwrap();
        let truth = Isometry3::new(
            Vector3::new(0.004, -0.003, 0.002),
            Vector3::new(0.02, -0.01, 0.03),
        );
        let source = target.transform(&truth.inverse());
        for metric in [IcpMetric::PointToPoint, IcpMetric::PointToPlane] {
            let icp = Icp {
                metric,
                max_iterations: 100,
                ..Icp::default()
            };
            let r = icp
                .register(&source, &target, &Isometry3::identity())
                .unwrap();
            let e = truth.inverse() * r.pose;
            assert_eq!(r.status, IcpStatus::Converged, "{metric:?}");
            assert!(
                e.translation.vector.norm() < 1e-6 && e.rotation.angle() < 1e-5,
                "{metric:?}: {e:?}"
            );
            assert!(r.fitness > 0.99 && r.inlier_rmse < 1e-6);
            assert!(r.history.first().unwrap() > r.history.last().unwrap());
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(100))]
        /// Matches through the lists, the slots kept around far points
        /// and clear balls are the nearest within the gate, call after
        /// call, as brute force finds them: small steps (the lists answer),
        /// large ones (the tree does), tiny ones after the lists (the kept
        /// slots answer points off the surface), and points with nothing
        /// near (clear balls).
        #[test]
        fn matches_are_the_nearest_within_the_gate(
            grid in proptest::collection::vec(proptest::array::uniform3(0u8..8), 20..200),
            far in proptest::collection::vec(proptest::array::uniform3(-0.3..0.3f64), 0..10),
            steps in proptest::collection::vec(
                (
                    proptest::array::uniform3(-0.01..0.01f64),
                    proptest::array::uniform3(-0.05..0.05f64),
                    proptest::sample::select(vec![1.0, 0.1, 1e-3, 0.0]),
                ),
                1..12,
            ),
            gate in 0.004..0.03f64,
        ) {
            let mut points: Vec<Point3<f64>> =
                grid.iter().map(|p| Point3::from(p.map(|v| f64::from(v) * 0.005))).collect();
            points.extend(far.iter().map(|p| Point3::from(*p)));
            let target = PointCloud::from_points(points.clone()).0;
            let source = PointCloud::from_points(
                points.iter().map(|p| p + Vector3::new(0.002, -0.001, 0.003)).collect(),
            )
            .0;
            let matcher = Matcher::new(&target).unwrap();
            let mut track = Track::new(source.len());
            let mut pose = Isometry3::identity();
            for (call, (t, r, size)) in steps.into_iter().enumerate() {
                pose = Isometry3::new(size * Vector3::from(t), size * Vector3::from(r)) * pose;
                let pairs = matcher.match_points(&source, &pose, gate, &mut track, call);
                let mut matched = pairs.iter().map(|p| (&p.moved, p.target)).peekable();
                for p in source.points() {
                    let q = pose * p;
                    let nearest = brute_nearest(&target, &q);
                    if nearest <= gate {
                        let (mq, j) = matched.next().unwrap();
                        proptest::prop_assert_eq!(*mq, q);
                        proptest::prop_assert_eq!((q - target.points()[j]).norm(), nearest);
                    } else {
                        proptest::prop_assert!(matched.peek().is_none_or(|(mq, _)| **mq != q));
                    }
                }
                proptest::prop_assert!(matched.next().is_none());
            }
        }
    }

    /// A target of one repeated point and a source with a point far out:
    /// many passes (so the lists are built), every match the one point,
    /// the far one never matched, nothing non-finite.
    #[test]
    fn a_repeated_target_and_a_far_source_point() {
        let target = PointCloud::from_points(vec![Point3::new(0.1, 0.2, 0.3); 5000]).0;
        let mut points = vec![Point3::new(0.1, 0.2, 0.305); 10];
        // The farthest a cloud holds.
        points.push(Point3::new(1e100, -1e100, 1e100));
        let source = PointCloud::from_points(points).0;
        let icp = Icp {
            max_iterations: 12,
            rmse_change: 0.0,
            tolerance: 1e-300,
            ..Icp::default()
        };
        let r = icp
            .register(&source, &target, &Isometry3::identity())
            .unwrap();
        assert!((r.fitness - 10.0 / 11.0).abs() < 1e-12, "{r:?}");
        assert!(r.inlier_rmse < 1e-9 && r.history.iter().all(|v| v.is_finite()));
        assert!(r.pose.translation.vector.iter().all(|v| v.is_finite()));
        // Passes past the one that builds the lists, the cloud moving.
        let matcher = Matcher::new(&target).unwrap();
        let mut track = Track::new(source.len());
        for call in 0..8 {
            let pose = Isometry3::translation(0.0, 0.0, -0.001 * call as f64);
            let pairs = matcher.match_points(&source, &pose, 0.02, &mut track, call);
            assert_eq!(pairs.len(), 10);
            assert!(pairs.iter().all(|p| p.at == target.points()[0]));
        }
        assert!(matcher.lists.get().is_some());
    }

    /// A source half past the target's edge and settling: once the lists
    /// are built, the points matched far beyond the edge keep the slots
    /// around them and answer from those, each answer still the nearest
    /// of all, until a larger step sends them back to the tree.
    #[test]
    fn points_past_the_edge_answer_from_the_slots_kept() {
        let target = patch();
        let source = target.transform(&Isometry3::translation(0.12, 0.0, 0.01));
        let matcher = Matcher::new(&target).unwrap();
        let mut track = Track::new(source.len());
        let gate = 0.05;
        let mut kept = Vec::new();
        for call in 0..10 {
            // Tiny steps, then one of 2 cm.
            let x = if call < 9 { 1e-5 * call as f64 } else { -0.02 };
            let pose = Isometry3::translation(x, 0.0, 0.0);
            let pairs = matcher.match_points(&source, &pose, gate, &mut track, call);
            let mut matched = 0;
            for p in source.points() {
                let q = pose * p;
                let nearest = brute_nearest(&target, &q);
                if nearest <= gate {
                    let pair = &pairs[matched];
                    assert_eq!(pair.moved, q);
                    assert_eq!((q - target.points()[pair.target]).norm(), nearest);
                    matched += 1;
                }
            }
            assert_eq!(matched, pairs.len());
            kept.push(
                track
                    .seen
                    .iter()
                    .filter(|s| matches!(s, Seen::Around { .. }))
                    .count(),
            );
        }
        // None before the lists; while settling, most of the 1600 (a
        // centimetre above the surface or past its edge, too far for the
        // lists' proof); fewer after the large step.
        assert!(kept[..LISTS_FROM_CALL].iter().all(|&k| k == 0), "{kept:?}");
        assert!(
            kept[LISTS_FROM_CALL..9].iter().all(|&k| k > 800),
            "{kept:?}"
        );
        assert!(kept[9] < 400, "{kept:?}");
    }

    #[test]
    fn far_clouds_and_bad_settings() {
        let target = patch();
        let source = target.transform(&Isometry3::translation(5.0, 0.0, 0.0));
        let r = Icp::default()
            .register(&source, &target, &Isometry3::identity())
            .unwrap();
        assert_eq!(r.status, IcpStatus::TooFewCorrespondences);
        assert_eq!(r.fitness, 0.0);
        let plane = Icp {
            metric: IcpMetric::PointToPlane,
            ..Icp::default()
        };
        assert!(
            plane
                .register(&source, &target, &Isometry3::identity())
                .is_err()
        );
        assert!(
            Icp {
                max_distance: 0.0,
                ..Icp::default()
            }
            .register(&source, &target, &Isometry3::identity())
            .is_err()
        );
        assert!(
            Icp::default()
                .register(&PointCloud::default(), &target, &Isometry3::identity())
                .is_err()
        );
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(Icp::default().register(&source, &target, &nan).is_err());
    }
}
