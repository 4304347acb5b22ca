//! The solver: each frame, the robot joints whose links best match the
//! human hand, inside the joint limits, warm-started from the last frame.
//!
//! The objective is dex-retargeting's: a Huber loss of each task
//! residual (mean over the vectors; weighted for DexPilot; per coordinate
//! for positions) plus `norm_delta · |x − x_last|²`, the pull toward the
//! last answer. dex-retargeting leaves that pull out of the value it hands
//! its optimizer while keeping it in the gradient; here both have it.
//!
//! It is minimised by projected Levenberg–Marquardt on the Huber
//! residuals (each weighted as iteratively reweighted least squares
//! does: `1/δ` in the quadratic zone, `1/|r|` beyond it), with analytic
//! Jacobians through the kinematic tree. Joints at a bound whose gradient
//! points outward leave the step; every trial point is clamped into the
//! bounds, so no iterate and no answer is outside a limit. When a joint
//! runs onto a bound, the other side of it is tried too (see `solve`).

use crate::config::{RetargetConfig, Task};
use crate::error::{Error, Result};
use crate::keypoints::HandKeypoints;
use phalanx_kinematics::{Deadline, KinematicTree};
use phalanx_math::na::{Isometry3, Matrix3xX, Vector3};
use phalanx_sensors::OneEuro;
use std::time::Duration;

/// How far (rad) a joint must travel onto a bound in one frame for the
/// solver to try the other side of it. Smaller moves are a joint resting
/// on its stop, which a second solve would only confirm.
const PINNED_TRAVEL: f64 = 0.05;

/// How hard the solver tries on each frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Most Levenberg–Marquardt iterations per frame.
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the objective by less than this
    /// fraction of it. Where targets are out of reach the objective has
    /// long flat valleys; creeping along them changes the answer's fit in
    /// the sixth digit and costs tens of iterations.
    pub tolerance: f64,
    /// Wall-clock budget per frame (`None`: the iteration count alone).
    pub budget: Option<Duration>,
}

impl Default for SolveOptions {
    /// 100 iterations, tolerance 1e-5, 5 ms.
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-5,
            budget: Some(Duration::from_millis(5)),
        }
    }
}

/// How a frame ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RetargetStatus {
    /// The objective stopped falling (or no step can lower it).
    Converged,
    /// [`SolveOptions::max_iterations`] ran out first; the answer is the
    /// best point found, inside the limits.
    IterationLimit,
    /// The budget ran out first; the answer is the best point found.
    Deadline,
    /// The frame held NaN, infinite or absurd keypoints: the last answer
    /// was kept.
    Held,
}

/// What one frame did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RetargetReport {
    /// How it ended.
    pub status: RetargetStatus,
    /// Iterations run.
    pub iterations: usize,
    /// The objective at the warm start (the last answer).
    pub start_objective: f64,
    /// The objective at the answer; never above `start_objective`.
    pub objective: f64,
}

/// One task residual: `p(task) − p(origin) − target`, or `p(task) −
/// target` without an origin. Links are indices into the retargeter's
/// list of links the objective reads.
#[derive(Debug, Clone, PartialEq)]
struct Term {
    origin: Option<usize>,
    task: usize,
    /// The human keypoints: (origin, task); origin unused for positions.
    human: (usize, usize),
    /// The solved variables that move either link, ascending: the only
    /// non-zero columns of the residual's Jacobian (a fingertip pair
    /// reads about half a hand's joints).
    columns: Vec<usize>,
}

/// The filter on the joint positions a retargeter hands out.
#[derive(Debug, Clone)]
enum OutputFilter {
    /// dex-retargeting's `y += α (x − y)`.
    LowPass(f64),
    /// One filter per moving joint.
    OneEuro(Vec<OneEuro>),
}

/// The kind of loss, with DexPilot's pinch state.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    Vector,
    Position,
    DexPilot {
        fingers: usize,
        project_dist: f64,
        escape_dist: f64,
        /// Whether each fingertip pair is pinched, kept across frames.
        projected: Vec<bool>,
    },
}

/// Retargets human hand frames onto one robot hand.
///
/// ```
/// use phalanx_retarget::{HandKeypoints, RetargetConfig, RetargetStatus, Retargeter};
/// use phalanx_kinematics::KinematicTree;
/// // A finger of two links; its tip should point where the human index does.
/// let urdf = r#"<robot name="f"><link name="palm"/><link name="l1"/><link name="tip"/>
///   <joint name="j1" type="revolute"><parent link="palm"/><child link="l1"/>
///     <axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
///   <joint name="t" type="fixed"><parent link="l1"/><child link="tip"/>
///     <origin xyz="0.1 0 0"/></joint></robot>"#;
/// let yaml = "retargeting:\n  type: vector\n  urdf_path: f.urdf\n  \
///     target_origin_link_names: [palm]\n  target_task_link_names: [tip]\n  \
///     target_link_human_indices: [[0], [8]]\n";
/// let config = RetargetConfig::from_yaml_str(yaml, ".".as_ref())?;
/// let mut r = Retargeter::with_tree(&config, KinematicTree::from_urdf_str(urdf)?)?;
/// let mut row = [0.0; 63];
/// (row[24], row[25]) = (0.0707, 0.0707); // the index tip 10 cm out at 45°
/// let hand = HandKeypoints::from_slice(&row)?;
/// let report = r.retarget(&hand)?;
/// assert_eq!(report.status, RetargetStatus::Converged);
/// assert!(report.objective < report.start_objective);
/// // The pull toward the start (0 rad) holds the first answer short;
/// // warm-started from it, the next frame gets there.
/// assert!((r.variables()[0] - std::f64::consts::FRAC_PI_4).abs() < 0.02);
/// for _ in 0..5 {
///     r.retarget(&hand)?;
/// }
/// assert!((r.variables()[0] - std::f64::consts::FRAC_PI_4).abs() < 1e-3);
/// # Ok::<(), phalanx_retarget::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Retargeter {
    tree: KinematicTree,
    kind: Kind,
    /// Tree link indices the objective reads, each once.
    links: Vec<usize>,
    terms: Vec<Term>,
    scaling: f64,
    norm_delta: f64,
    huber_delta: f64,
    /// The variables solved for, as indices into the tree's `q`.
    solved: Vec<usize>,
    /// The bounds of each solved variable.
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The last answer, one value per tree variable.
    last: Vec<f64>,
    options: SolveOptions,
    filter: Option<OutputFilter>,
    /// The filtered joint positions (all moving joints), once a frame ran.
    filtered: Option<Vec<f64>>,
    /// Frames held because their keypoints were not finite.
    held: u64,
    scratch: Scratch,
}

/// Buffers reused by every frame, sized once.
#[derive(Debug, Clone)]
struct Scratch {
    frames: Vec<Isometry3<f64>>,
    jacobians: Vec<Matrix3xX<f64>>,
    targets: Vec<Vector3<f64>>,
    weights: Vec<f64>,
    q: Vec<f64>,
    gradient: Vec<f64>,
    hessian: Vec<f64>,
    system: Vec<f64>,
    step: Vec<f64>,
    row: Vec<f64>,
    free: Vec<usize>,
    /// The solved variables: the current point, a trial, a second start.
    x: Vec<f64>,
    trial: Vec<f64>,
    retry: Vec<f64>,
    /// The frames of the last accepted point.
    accepted: Vec<Isometry3<f64>>,
    /// DexPilot's human vectors and pinch state for this frame.
    human: Vec<Vector3<f64>>,
    pinch: Vec<bool>,
    /// Every moving joint's position, for the output filter.
    positions: Vec<f64>,
}

impl Retargeter {
    /// A retargeter for `config`, loading the URDF it names.
    ///
    /// # Errors
    ///
    /// As [`KinematicTree::from_urdf_file`] and [`Retargeter::with_tree`].
    pub fn new(config: &RetargetConfig) -> Result<Self> {
        let tree = KinematicTree::from_urdf_file(&config.urdf_path)?;
        Self::with_tree(config, tree)
    }

    /// A retargeter for `config` on `tree` (the config's URDF path is not
    /// read).
    ///
    /// # Errors
    ///
    /// [`Error::MissingLinks`] naming every link the config names that the
    /// tree lacks, [`Error::MissingJoints`] for target joints it does not
    /// move, [`Error::Config`] for a mimic joint whose limits its master's
    /// cannot meet.
    pub fn with_tree(config: &RetargetConfig, tree: KinematicTree) -> Result<Self> {
        let missing: Vec<String> = config
            .links()
            .into_iter()
            .filter(|l| tree.link_index(l).is_none())
            .map(str::to_string)
            .collect();
        if !missing.is_empty() {
            return Err(Error::MissingLinks(missing));
        }
        let mut links: Vec<usize> = Vec::new();
        let mut slot = |name: &str| {
            // Every name was found above.
            let i = tree.link_index(name).unwrap_or(0);
            match links.iter().position(|&l| l == i) {
                Some(k) => k,
                None => {
                    links.push(i);
                    links.len() - 1
                }
            }
        };
        let (kind, mut terms): (Kind, Vec<Term>) = match &config.task {
            Task::Vector {
                origins,
                tasks,
                human,
            } => (
                Kind::Vector,
                origins
                    .iter()
                    .zip(tasks)
                    .zip(human)
                    .map(|((o, t), &h)| Term {
                        origin: Some(slot(o)),
                        task: slot(t),
                        human: h,
                        columns: Vec::new(),
                    })
                    .collect(),
            ),
            Task::Position { links: l, human } => (
                Kind::Position,
                l.iter()
                    .zip(human)
                    .map(|(t, &h)| Term {
                        origin: None,
                        task: slot(t),
                        human: (0, h),
                        columns: Vec::new(),
                    })
                    .collect(),
            ),
            Task::DexPilot {
                wrist,
                tips,
                project_dist,
                escape_dist,
            } => {
                let names: Vec<&str> = std::iter::once(wrist.as_str())
                    .chain(tips.iter().map(String::as_str))
                    .collect();
                let terms: Vec<Term> = dexpilot_pairs(tips.len())
                    .into_iter()
                    .map(|(o, t)| Term {
                        origin: Some(slot(names[o])),
                        task: slot(names[t]),
                        // Human keypoints 4 apart: wrist, thumb tip, index tip, ...
                        human: (4 * o, 4 * t),
                        columns: Vec::new(),
                    })
                    .collect();
                let f = tips.len();
                (
                    Kind::DexPilot {
                        fingers: f,
                        project_dist: *project_dist,
                        escape_dist: *escape_dist,
                        projected: vec![false; f * (f - 1) / 2],
                    },
                    terms,
                )
            }
        };

        let names: Vec<&str> = tree.variable_names().collect();
        let solved: Vec<usize> = match &config.target_joints {
            None => (0..tree.dof()).collect(),
            Some(joints) => {
                let missing: Vec<String> = joints
                    .iter()
                    .filter(|j| !names.contains(&j.as_str()))
                    .cloned()
                    .collect();
                if !missing.is_empty() {
                    return Err(Error::MissingJoints(missing));
                }
                joints
                    .iter()
                    .filter_map(|j| names.iter().position(|n| n == j))
                    .collect()
            }
        };
        let (lower, upper) = variable_bounds(&tree)?;
        // dex-retargeting starts from the middle of the limits; joints not
        // solved for are held at zero, clamped into their limits.
        let last: Vec<f64> = (0..tree.dof())
            .map(|v| {
                if solved.contains(&v) {
                    0.5 * (lower[v] + upper[v])
                } else {
                    0.0f64.clamp(lower[v], upper[v])
                }
            })
            .collect();
        for term in &mut terms {
            let moving: Vec<usize> = term
                .origin
                .into_iter()
                .chain([term.task])
                .flat_map(|slot| tree.variables_moving(links[slot]))
                .collect();
            term.columns = (0..solved.len())
                .filter(|&a| moving.contains(&solved[a]))
                .collect();
        }
        let (n, m, l) = (tree.dof(), solved.len(), links.len());
        let solved_lower = solved.iter().map(|&v| lower[v]).collect();
        let solved_upper = solved.iter().map(|&v| upper[v]).collect();
        let scratch = Scratch {
            frames: vec![Isometry3::identity(); tree.link_count()],
            jacobians: vec![Matrix3xX::zeros(n); l],
            targets: vec![Vector3::zeros(); terms.len()],
            weights: vec![0.0; terms.len()],
            q: last.clone(),
            gradient: vec![0.0; m],
            hessian: vec![0.0; m * m],
            system: vec![0.0; m * m],
            step: vec![0.0; m],
            row: vec![0.0; 4 * m],
            free: Vec::with_capacity(m),
            x: vec![0.0; m],
            trial: vec![0.0; m],
            retry: Vec::with_capacity(m),
            accepted: vec![Isometry3::identity(); tree.link_count()],
            human: Vec::with_capacity(terms.len()),
            pinch: Vec::with_capacity(terms.len()),
            positions: vec![0.0; tree.joints().len()],
        };
        Ok(Self {
            tree,
            kind,
            links,
            terms,
            scaling: config.scaling,
            norm_delta: config.norm_delta,
            huber_delta: config.huber_delta,
            solved,
            lower: solved_lower,
            upper: solved_upper,
            last,
            options: SolveOptions::default(),
            filter: None,
            filtered: None,
            held: 0,
            scratch,
        })
    }

    /// The same retargeter with other [`SolveOptions`].
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for no iterations or a tolerance that
    /// is negative or not finite.
    pub fn with_options(mut self, options: SolveOptions) -> Result<Self> {
        if options.max_iterations == 0 {
            return Err(Error::InvalidParameter {
                name: "max_iterations",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        phalanx_math::check::non_negative("tolerance", options.tolerance)?;
        self.options = options;
        Ok(self)
    }

    /// The same retargeter with dex-retargeting's output low-pass
    /// `y += α (x − y)` on the joint positions (α in (0, 1]; the config's
    /// `low_pass_alpha` is [`RetargetConfig::low_pass_alpha`]).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for α outside (0, 1].
    pub fn with_low_pass(mut self, alpha: f64) -> Result<Self> {
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(Error::InvalidParameter {
                name: "low_pass_alpha",
                value: alpha,
                reason: "must lie in (0, 1]",
            });
        }
        self.filter = Some(OutputFilter::LowPass(alpha));
        self.filtered = None;
        Ok(self)
    }

    /// The same retargeter with a One Euro filter on each joint position
    /// (`filter`'s settings, its state cleared): smooth while the hand
    /// rests, little lag when it moves. Its `sample_hz` should be the
    /// frame rate.
    pub fn with_one_euro(mut self, filter: OneEuro) -> Self {
        let mut fresh = filter;
        fresh.reset();
        self.filter = Some(OutputFilter::OneEuro(vec![fresh; self.tree.joints().len()]));
        self.filtered = None;
        self
    }

    /// The robot hand.
    pub fn tree(&self) -> &KinematicTree {
        &self.tree
    }

    /// The last answer, one value per independent joint of the tree.
    pub fn variables(&self) -> &[f64] {
        &self.last
    }

    /// Frames held so far because their keypoints were not finite.
    pub fn held(&self) -> u64 {
        self.held
    }

    /// Every moving joint's position for the last answer (mimic joints
    /// from their masters, filtered when asked), in the order of
    /// [`KinematicTree::joint_names`]; each inside its URDF limits.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if `positions` does not hold one value
    /// per moving joint.
    pub fn joint_positions_into(&self, positions: &mut [f64]) -> Result<()> {
        match &self.filtered {
            Some(f) => {
                phalanx_math::check::same_len("joint positions", f.len(), positions.len())?;
                positions.copy_from_slice(f);
            }
            None => self.expand(&self.last, positions)?,
        }
        Ok(())
    }

    /// The tree's joint positions for `q`, each clamped into its URDF
    /// limits (a mimic can leave them by a rounding error).
    fn expand(&self, q: &[f64], positions: &mut [f64]) -> Result<()> {
        self.tree.joint_positions_into(q, positions)?;
        clamp_to_limits(&self.tree, positions);
        Ok(())
    }

    /// The objective of joint values `q` (one per tree variable) for
    /// `hand`, with the pull toward the last answer; DexPilot's pinch state
    /// is that of the last frame.
    ///
    /// # Errors
    ///
    /// As [`KinematicTree::fk_into`]; [`Error::NonFinite`] for a hand
    /// that is not finite.
    pub fn objective(&mut self, q: &[f64], hand: &HandKeypoints) -> Result<f64> {
        finite(hand)?;
        self.set_targets(hand, false);
        let x: Vec<f64> = self.solved.iter().map(|&v| q[v]).collect();
        self.scratch.q.copy_from_slice(q);
        self.evaluate(&x)
    }

    /// How far the last answer is from `hand`, in metres: the mean over
    /// the config's vectors of `|robot vector − scaling · human vector|`
    /// (DexPilot: all its vectors, as the human hand has them, pinch or
    /// not), or for positions the mean distance of each link from its
    /// keypoint. This is the score `dex_peer.py score` gives, so answers
    /// of both solvers compare frame by frame.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a hand that is not finite; as
    /// [`KinematicTree::fk_into`].
    pub fn task_error(&mut self, hand: &HandKeypoints) -> Result<f64> {
        let last = core::mem::take(&mut self.last);
        let error = self.task_error_of(&last, hand);
        self.last = last;
        error
    }

    /// [`Retargeter::task_error`] of joint values `q` (one per tree
    /// variable), another solver's answer for instance.
    ///
    /// # Errors
    ///
    /// As [`Retargeter::task_error`], and [`KinematicTree::fk_into`]'s
    /// for a `q` of the wrong length.
    pub fn task_error_of(&mut self, q: &[f64], hand: &HandKeypoints) -> Result<f64> {
        finite(hand)?;
        self.tree.fk_into(q, &mut self.scratch.frames)?;
        let p = |slot: usize| self.scratch.frames[self.links[slot]].translation.vector;
        let total: f64 = self
            .terms
            .iter()
            .map(|t| match t.origin {
                Some(o) => {
                    let human = hand.point(t.human.1) - hand.point(t.human.0);
                    (p(t.task) - p(o) - self.scaling * human).norm()
                }
                None => (p(t.task) - hand.point(t.human.1)).norm(),
            })
            .sum();
        Ok(total / self.terms.len() as f64)
    }

    /// Retargets one frame: solves from the last answer and keeps the
    /// result as the new last answer.
    ///
    /// # Errors
    ///
    /// Only for an internal failure of the kinematics (a frame that
    /// overflows, which finite limits and a checked URDF rule out); a
    /// frame of NaN keypoints is [`RetargetStatus::Held`], not an error.
    pub fn retarget(&mut self, hand: &HandKeypoints) -> Result<RetargetReport> {
        if !hand.is_finite() {
            self.held += 1;
            return Ok(RetargetReport {
                status: RetargetStatus::Held,
                iterations: 0,
                start_objective: f64::NAN,
                objective: f64::NAN,
            });
        }
        self.set_targets(hand, true);
        let report = self.solve()?;
        if self.filter.is_some() {
            let mut now = core::mem::take(&mut self.scratch.positions);
            self.expand(&self.last, &mut now)?;
            let y = self.filtered.get_or_insert_with(|| now.clone());
            match &mut self.filter {
                Some(OutputFilter::LowPass(alpha)) => {
                    for (y, x) in y.iter_mut().zip(&now) {
                        *y += *alpha * (x - *y);
                    }
                }
                Some(OutputFilter::OneEuro(filters)) => {
                    for ((y, &x), f) in y.iter_mut().zip(&now).zip(filters) {
                        *y = f.update(x).unwrap_or(x);
                    }
                }
                None => {}
            }
            // Both mix answers inside the limits; rounding aside, so are
            // they, and the clamp makes it exact.
            clamp_to_limits(&self.tree, y);
            self.scratch.positions = now;
        }
        Ok(report)
    }

    /// The target of each term for `hand`, and DexPilot's weights (its
    /// pinch state moves on only when `advance`).
    fn set_targets(&mut self, hand: &HandKeypoints, advance: bool) {
        let s = self.scaling;
        let human = |(o, t): (usize, usize)| hand.point(t) - hand.point(o);
        let n = self.terms.len() as f64;
        match &mut self.kind {
            Kind::Vector => {
                for (k, term) in self.terms.iter().enumerate() {
                    self.scratch.targets[k] = s * human(term.human);
                    self.scratch.weights[k] = 1.0 / n;
                }
            }
            Kind::Position => {
                for (k, term) in self.terms.iter().enumerate() {
                    self.scratch.targets[k] = hand.point(term.human.1);
                    // The mean is over coordinates: three per link.
                    self.scratch.weights[k] = 1.0 / (3.0 * n);
                }
            }
            Kind::DexPilot {
                fingers,
                project_dist,
                escape_dist,
                projected,
            } => {
                let f = *fingers;
                let pairs = projected.len();
                let thumb_pairs = f - 1;
                let vectors = &mut self.scratch.human;
                vectors.clear();
                vectors.extend(self.terms.iter().map(|t| human(t.human)));
                let state = &mut self.scratch.pinch;
                state.clone_from(projected);
                for (k, p) in state.iter_mut().enumerate().take(thumb_pairs) {
                    let d = vectors[k].norm();
                    if d < *project_dist {
                        *p = true;
                    } else if d > *escape_dist {
                        *p = false;
                    }
                }
                // A pair of fingers pinches when both pinch the thumb and
                // they are within 3 cm (dex-retargeting's fixed figure).
                let mut k = thumb_pairs;
                for i in 0..f.saturating_sub(2) {
                    for j in i + 1..f - 1 {
                        state[k] = state[i] && state[j] && vectors[k].norm() <= 0.03;
                        k += 1;
                    }
                }
                let wrist_weight = (pairs + f) as f64;
                for (k, &v) in vectors.iter().enumerate() {
                    let (target, weight) = if k < pairs && state[k] {
                        // Thumb pinches pull to 0.1 mm, finger pairs to 3 cm.
                        let gap = if k < thumb_pairs { 1e-4 } else { 3e-2 };
                        let high = if k < thumb_pairs { 200.0 } else { 400.0 };
                        (v / (v.norm() + 1e-6) * gap, high)
                    } else if k < pairs {
                        (s * v, 1.0)
                    } else {
                        (s * v, wrist_weight)
                    };
                    self.scratch.targets[k] = target;
                    self.scratch.weights[k] = weight / n;
                }
                if advance {
                    projected.clone_from(state);
                }
            }
        }
    }

    /// The objective at solved values `x` (the rest of `scratch.q` as it
    /// is), leaving the frames of `x` in the scratch.
    fn evaluate(&mut self, x: &[f64]) -> Result<f64> {
        for (&v, &xv) in self.solved.iter().zip(x) {
            self.scratch.q[v] = xv;
        }
        self.tree
            .fk_into(&self.scratch.q, &mut self.scratch.frames)?;
        let delta = self.huber_delta;
        let mut f = 0.0;
        for (k, term) in self.terms.iter().enumerate() {
            let r = self.residual(term, k);
            let w = self.scratch.weights[k];
            f += w * match self.kind {
                Kind::Position => r.iter().map(|&c| huber(c.abs(), delta)).sum::<f64>(),
                _ => huber(r.norm(), delta),
            };
        }
        let pull: f64 = self
            .solved
            .iter()
            .zip(x)
            .map(|(&v, &xv)| (xv - self.last[v]).powi(2))
            .sum();
        Ok(f + self.norm_delta * pull)
    }

    fn residual(&self, term: &Term, k: usize) -> Vector3<f64> {
        let p = |slot: usize| self.scratch.frames[self.links[slot]].translation.vector;
        let origin = term.origin.map_or_else(Vector3::zeros, p);
        p(term.task) - origin - self.scratch.targets[k]
    }

    /// The gradient and the reweighted Gauss–Newton matrix at the point
    /// whose frames are in the scratch.
    fn linearise(&mut self, x: &[f64]) -> Result<()> {
        let m = self.solved.len();
        for (slot, &link) in self.links.iter().enumerate() {
            self.tree.position_jacobian_into(
                &self.scratch.frames,
                link,
                &mut self.scratch.jacobians[slot],
            )?;
        }
        let delta = self.huber_delta;
        let Scratch {
            frames,
            jacobians,
            targets,
            weights,
            gradient: g,
            hessian: h,
            row: d,
            ..
        } = &mut self.scratch;
        g.fill(0.0);
        h.fill(0.0);
        // d holds the term's d(residual)/dx on its k columns, one row per
        // coordinate, then the row along the residual.
        for (k, term) in self.terms.iter().enumerate() {
            let w = weights[k];
            let p = |slot: usize| frames[self.links[slot]].translation.vector;
            let origin = term.origin.map_or_else(Vector3::zeros, p);
            let r = p(term.task) - origin - targets[k];
            let cols = &term.columns;
            let n = cols.len();
            let d = &mut d[..4 * n];
            // Jacobians are column-major 3 × dof.
            let task = jacobians[term.task].as_slice();
            let from = term.origin.map(|s| jacobians[s].as_slice());
            for (a, &col) in cols.iter().enumerate() {
                let v = self.solved[col];
                for c in 0..3 {
                    d[c * n + a] = task[3 * v + c] - from.map_or(0.0, |o| o[3 * v + c]);
                }
            }
            let (rows, along) = d.split_at_mut(3 * n);
            // The curvature of each row of d: three coordinates and the
            // row along the residual (unused, and zero, unless set below).
            let mut curvature = [0.0; 4];
            along.fill(0.0);
            match self.kind {
                Kind::Position => {
                    for c in 0..3 {
                        let a = r[c].abs();
                        let (slope, k) = if a < delta {
                            (r[c] / delta, 1.0 / delta)
                        } else {
                            (r[c].signum(), 1.0 / a)
                        };
                        add_scaled(g, cols, &rows[c * n..(c + 1) * n], w * slope);
                        curvature[c] = w * k;
                    }
                }
                _ => {
                    let a = r.norm();
                    // The Hessian of ρ(|r|) in r is (ρ'/|r|)·I in the
                    // quadratic zone and (I − r̂r̂ᵀ)/|r| beyond it, where the
                    // loss grows linearly along r̂.
                    let k = if a < delta { 1.0 / delta } else { 1.0 / a };
                    for c in 0..3 {
                        add_scaled(g, cols, &rows[c * n..(c + 1) * n], w * k * r[c]);
                    }
                    curvature = [w * k, w * k, w * k, 0.0];
                    if a >= delta {
                        for (col, e) in along[..n].iter_mut().enumerate() {
                            *e = (0..3).map(|c| r[c] / a * rows[c * n + col]).sum();
                        }
                        curvature[3] = -w * k;
                    }
                }
            }
            add_gram_upper(h, m, cols, d, curvature);
        }
        // Mirror the upper triangle.
        for i in 0..m {
            for j in 0..i {
                h[i * m + j] = h[j * m + i];
            }
        }
        for (i, (&v, &xv)) in self.solved.iter().zip(x).enumerate() {
            g[i] += 2.0 * self.norm_delta * (xv - self.last[v]);
            h[i * m + i] += 2.0 * self.norm_delta;
        }
        Ok(phalanx_math::check::all_finite(
            "gradient",
            g.iter().copied(),
        )?)
    }

    fn solve(&mut self) -> Result<RetargetReport> {
        let deadline = self
            .options
            .budget
            .map_or_else(Deadline::never, Deadline::after);
        self.scratch.q.copy_from_slice(&self.last);
        let mut x = core::mem::take(&mut self.scratch.x);
        for (xi, (&v, (&lo, &hi))) in x
            .iter_mut()
            .zip(self.solved.iter().zip(self.lower.iter().zip(&self.upper)))
        {
            *xi = self.last[v].clamp(lo, hi);
        }
        let start = self.evaluate(&x)?;
        let (mut f, mut status, mut iterations) = self.descend(&mut x, start, &deadline)?;
        // A joint driven onto a bound this frame may have been driven there
        // across a saddle: a straight finger shortens bending either way,
        // and the local model picks a side. The other side is tried by
        // reflecting those joints about their warm start; the lower
        // objective is kept.
        let mut retry = core::mem::take(&mut self.scratch.retry);
        retry.clear();
        let mut pinned_any = false;
        for ((&v, &xi), (&lo, &hi)) in self
            .solved
            .iter()
            .zip(&x)
            .zip(self.lower.iter().zip(&self.upper))
        {
            let warm = self.last[v].clamp(lo, hi);
            let pinned = (xi <= lo || xi >= hi) && (xi - warm).abs() > PINNED_TRAVEL;
            pinned_any |= pinned;
            retry.push(if pinned {
                (2.0 * warm - xi).clamp(lo, hi)
            } else {
                warm
            });
        }
        if pinned_any && !deadline.passed() {
            let f_retry = self.evaluate(&retry)?;
            let (f2, status2, iterations2) = self.descend(&mut retry, f_retry, &deadline)?;
            iterations += iterations2;
            if f2 < f {
                core::mem::swap(&mut x, &mut retry);
                (f, status) = (f2, status2);
            }
        }
        for (&v, &xv) in self.solved.iter().zip(&x) {
            self.last[v] = xv;
        }
        self.scratch.x = x;
        self.scratch.retry = retry;
        self.scratch.q.copy_from_slice(&self.last);
        Ok(RetargetReport {
            status,
            iterations,
            start_objective: start,
            objective: f,
        })
    }

    /// Projected Levenberg–Marquardt from `x` (objective `f`, its frames
    /// in the scratch) until it converges or a limit runs out; `x` ends at
    /// the best point found. Returns its objective, how it ended and the
    /// iterations run.
    fn descend(
        &mut self,
        x: &mut Vec<f64>,
        mut f: f64,
        deadline: &Deadline,
    ) -> Result<(f64, RetargetStatus, usize)> {
        let m = self.solved.len();
        let mut trial = core::mem::take(&mut self.scratch.trial);
        let mut accepted = core::mem::take(&mut self.scratch.accepted);
        accepted.copy_from_slice(&self.scratch.frames);
        // Damped from the start: these fits keep residuals of centimetres,
        // where the Gauss–Newton model overshoots; starting at 0.1 rather
        // than 1e-4 refuses a third as many steps (Allegro DexPilot: 3563
        // iterations for the shared sequence, 2370) at the same fit.
        let (mut mu, mut nu) = (0.1, 2.0);
        let mut status = RetargetStatus::IterationLimit;
        let mut iterations = 0;
        let mut linearised = false;
        while iterations < self.options.max_iterations {
            if deadline.passed() {
                status = RetargetStatus::Deadline;
                break;
            }
            iterations += 1;
            if !linearised {
                self.linearise(x)?;
                linearised = true;
            }
            // Joints held at a bound by the gradient leave the step.
            let g = &self.scratch.gradient;
            self.scratch.free.clear();
            for i in 0..m {
                let at_lower = x[i] <= self.lower[i] && g[i] > 0.0;
                let at_upper = x[i] >= self.upper[i] && g[i] < 0.0;
                if !(at_lower || at_upper) {
                    self.scratch.free.push(i);
                }
            }
            let largest = self
                .scratch
                .free
                .iter()
                .map(|&i| g[i].abs())
                .fold(0.0, f64::max);
            if self.scratch.free.is_empty() || largest <= 1e-14 {
                status = RetargetStatus::Converged;
                break;
            }
            let mut improved = false;
            if self.step_on_free(x, mu) {
                trial.copy_from_slice(x);
                let mut largest_move = 0.0f64;
                for (a, &i) in self.scratch.free.iter().enumerate() {
                    trial[i] = (x[i] + self.scratch.step[a]).clamp(self.lower[i], self.upper[i]);
                    largest_move = largest_move.max((trial[i] - x[i]).abs());
                }
                let f_trial = self.evaluate(&trial)?;
                if f_trial < f {
                    let gain = f - f_trial;
                    // Nielsen's update from the gain ratio: the damping
                    // falls as far as the model earned, so it does not
                    // swing between accepted and refused steps.
                    let predicted = self.predicted_decrease(x, &trial);
                    let ratio = if predicted > 0.0 {
                        gain / predicted
                    } else {
                        1.0
                    };
                    mu = (mu * (1.0 / 3.0f64).max(1.0 - (2.0 * ratio - 1.0).powi(3))).max(1e-12);
                    nu = 2.0;
                    core::mem::swap(x, &mut trial);
                    accepted.copy_from_slice(&self.scratch.frames);
                    f = f_trial;
                    linearised = false;
                    improved = true;
                    if gain <= self.options.tolerance * f || largest_move <= 1e-9 {
                        status = RetargetStatus::Converged;
                        break;
                    }
                } else {
                    // Back to the accepted point's frames, for the next
                    // linearisation.
                    self.scratch.frames.copy_from_slice(&accepted);
                }
            }
            if !improved {
                mu *= nu;
                nu *= 2.0;
                if mu > 1e10 {
                    // No step lowers the objective: a bound-constrained
                    // minimum to working precision.
                    status = RetargetStatus::Converged;
                    break;
                }
            }
        }
        self.scratch.trial = trial;
        self.scratch.accepted = accepted;
        Ok((f, status, iterations))
    }

    /// The decrease the quadratic model predicts from `x` to `trial`:
    /// `−gᵀd − ½ dᵀHd` with `d = trial − x`.
    fn predicted_decrease(&self, x: &[f64], trial: &[f64]) -> f64 {
        let m = self.solved.len();
        let (g, h) = (&self.scratch.gradient, &self.scratch.hessian);
        let mut linear = 0.0;
        let mut quadratic = 0.0;
        for i in 0..m {
            let di = trial[i] - x[i];
            if di == 0.0 {
                continue;
            }
            linear += g[i] * di;
            for j in 0..m {
                quadratic += di * h[i * m + j] * (trial[j] - x[j]);
            }
        }
        -linear - 0.5 * quadratic
    }

    /// The damped Gauss–Newton step `(H + μ·diag(H) + ε) dx = −g` over the
    /// free joints, into `scratch.step`. A free joint at a bound that the
    /// step would push further out is held too, and the step solved again
    /// (at most once per joint): clamping it instead would bend the step.
    /// `false` when the system is not positive definite.
    fn step_on_free(&mut self, x: &[f64], mu: f64) -> bool {
        let m = self.solved.len();
        for _ in 0..=m {
            let free = self.scratch.free.len();
            if free == 0 {
                return false;
            }
            let (g, h) = (&self.scratch.gradient, &self.scratch.hessian);
            let system = &mut self.scratch.system[..free * free];
            let step = &mut self.scratch.step[..free];
            let diag_max = self
                .scratch
                .free
                .iter()
                .map(|&i| h[i * m + i])
                .fold(0.0, f64::max);
            for (a, &i) in self.scratch.free.iter().enumerate() {
                for (b, &j) in self.scratch.free.iter().enumerate() {
                    system[a * free + b] = h[i * m + j];
                }
                system[a * free + a] += mu * h[i * m + i] + 1e-12 * (1.0 + diag_max);
                step[a] = -g[i];
            }
            if phalanx_math::cholesky_solve(system, free, step).is_err() {
                return false;
            }
            let before = free;
            let mut a = 0;
            self.scratch.free.retain(|&i| {
                let d = step[a];
                a += 1;
                !((x[i] <= self.lower[i] && d < 0.0) || (x[i] >= self.upper[i] && d > 0.0))
            });
            if self.scratch.free.len() == before {
                return true;
            }
        }
        false
    }
}

/// Each moving joint's position clamped into its URDF limits.
fn clamp_to_limits(tree: &KinematicTree, positions: &mut [f64]) {
    for (p, j) in positions.iter_mut().zip(tree.joints()) {
        if let Some(l) = j.limits {
            let (lo, hi) = l.electrical();
            *p = p.clamp(lo, hi);
        }
    }
}

/// [`Error::NonFinite`] for a hand that is not finite.
fn finite(hand: &HandKeypoints) -> Result<()> {
    if hand.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite {
            what: "keypoints",
            index: 0,
            value: f64::NAN,
        })
    }
}

/// `g[cols] += scale · row`.
fn add_scaled(g: &mut [f64], cols: &[usize], row: &[f64], scale: f64) {
    for (&i, &ri) in cols.iter().zip(row) {
        g[i] += scale * ri;
    }
}

/// The upper triangle of `h[cols, cols] += Σ_c curvature[c] · d_c d_cᵀ`
/// over the four rows `d_c` of `d` (each `cols.len()` long; `h` is
/// `m × m`, `cols` ascending), in one pass.
fn add_gram_upper(h: &mut [f64], m: usize, cols: &[usize], d: &[f64], curvature: [f64; 4]) {
    let n = cols.len();
    let (r0, rest) = d.split_at(n);
    let (r1, rest) = rest.split_at(n);
    let (r2, r3) = rest.split_at(n);
    let [k0, k1, k2, k3] = curvature;
    for (a, &i) in cols.iter().enumerate() {
        let (u0, u1, u2, u3) = (k0 * r0[a], k1 * r1[a], k2 * r2[a], k3 * r3[a]);
        let upper = &mut h[i * m..(i + 1) * m];
        for (b, &j) in cols.iter().enumerate().skip(a) {
            upper[j] += u0 * r0[b] + u1 * r1[b] + u2 * r2[b] + u3 * r3[b];
        }
    }
}

/// The Huber loss of a distance, as PyTorch's `SmoothL1Loss(beta = δ)`:
/// `x²/(2δ)` below δ, `x − δ/2` beyond.
fn huber(x: f64, delta: f64) -> f64 {
    if x < delta {
        0.5 * x * x / delta
    } else {
        x - 0.5 * delta
    }
}

/// DexPilot's vectors as (origin, task) indices into `[wrist, tip₁, …]`:
/// every fingertip pair (origin the later finger), then the wrist to each
/// tip, in dex-retargeting's order.
fn dexpilot_pairs(fingers: usize) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    for i in 1..fingers {
        for j in i + 1..=fingers {
            pairs.push((j, i));
        }
    }
    for i in 1..=fingers {
        pairs.push((0, i));
    }
    pairs
}

/// Each tree variable's bounds: its URDF limits, narrowed by the limits of
/// the mimic joints that follow it (`lo ≤ r·x + o ≤ hi`); ±10⁴ rad for an
/// unlimited joint, as dex-retargeting uses.
fn variable_bounds(tree: &KinematicTree) -> Result<(Vec<f64>, Vec<f64>)> {
    let limits = tree.variable_limits();
    let (mut lower, mut upper): (Vec<f64>, Vec<f64>) = limits
        .iter()
        .map(|l| l.map_or((-1e4, 1e4), |l| l.electrical()))
        .unzip();
    let names: Vec<&str> = tree.variable_names().collect();
    for (k, joint) in tree.joints().iter().enumerate() {
        let (Some(l), Some((v, ratio, offset))) = (joint.limits, tree.joint_source(k)) else {
            continue;
        };
        if joint.mimic.is_none() {
            continue;
        }
        let (lo, hi) = l.electrical();
        if ratio == 0.0 {
            if !(lo..=hi).contains(&offset) {
                return Err(Error::Config(format!(
                    "mimic joint {} sits at {offset}, outside its limits [{lo}, {hi}]",
                    joint.name
                )));
            }
            continue;
        }
        let (a, b) = ((lo - offset) / ratio, (hi - offset) / ratio);
        lower[v] = lower[v].max(a.min(b));
        upper[v] = upper[v].min(a.max(b));
        if lower[v] > upper[v] {
            return Err(Error::Config(format!(
                "mimic joint {}: no value of {} keeps it inside its limits [{lo}, {hi}]",
                joint.name, names[v]
            )));
        }
    }
    Ok((lower, upper))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two revolute joints in a row, both solved.
    fn two_joints() -> Retargeter {
        let urdf = r#"<robot name="f"><link name="palm"/><link name="l1"/><link name="tip"/>
          <joint name="j1" type="revolute"><parent link="palm"/><child link="l1"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
          <joint name="j2" type="revolute"><parent link="l1"/><child link="tip"/>
            <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
        let yaml = "retargeting:\n  type: vector\n  urdf_path: f.urdf\n  \
            target_origin_link_names: [palm]\n  target_task_link_names: [tip]\n  \
            target_link_human_indices: [[0], [8]]\n";
        let config = RetargetConfig::from_yaml_str(yaml, ".".as_ref()).unwrap();
        Retargeter::with_tree(&config, KinematicTree::from_urdf_str(urdf).unwrap()).unwrap()
    }

    /// The objective of a pose worked out by hand: the tip 10 cm out on
    /// j1's link at (q1, q2) against the index tip, Huber with δ = 2 cm, plus
    /// the pull toward the start (the middle of the limits, 0) at 4e-3.
    #[test]
    fn the_objective_is_the_huber_loss_plus_the_pull() {
        let mut r = two_joints();
        assert_eq!(r.variables(), [0.0, 0.0]);
        let (q1, q2): (f64, f64) = (0.3, -0.2);
        // j2 turns the tip about itself: the tip is 10 cm out along j1's link.
        let tip = (0.1 * q1.cos(), 0.1 * q1.sin());
        let pull = 4e-3 * (q1 * q1 + q2 * q2);
        for offset in [0.005, 0.05] {
            // The index tip `offset` beyond the robot's along x.
            let mut row = [0.0; 63];
            (row[24], row[25]) = (tip.0 + offset, tip.1);
            let hand = HandKeypoints::from_slice(&row).unwrap();
            let huber = if offset < 0.02 {
                0.5 * offset * offset / 0.02
            } else {
                offset - 0.01
            };
            let got = r.objective(&[q1, q2], &hand).unwrap();
            assert!((got - (huber + pull)).abs() < 1e-12, "{offset}: {got}");
        }
    }

    /// A master joint `a` in [−1, 1], a continuous joint `c`, and a mimic
    /// `b = ratio·a + offset` with limits `[lo, hi]`.
    fn bounds_of(ratio: f64, offset: f64, lo: f64, hi: f64) -> Result<(Vec<f64>, Vec<f64>)> {
        let urdf = format!(
            r#"<robot name="m"><link name="r"/><link name="a"/><link name="b"/><link name="c"/>
              <joint name="ja" type="revolute"><parent link="r"/><child link="a"/><axis xyz="0 0 1"/>
                <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
              <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
                <limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>
                <mimic joint="ja" multiplier="{ratio}" offset="{offset}"/></joint>
              <joint name="jc" type="continuous"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/></joint></robot>"#
        );
        variable_bounds(&KinematicTree::from_urdf_str(&urdf).unwrap())
    }

    /// Each variable's bounds: a mimic's own limits narrow its master's
    /// (offset and a negative ratio included), a continuous joint is
    /// bounded at ±10⁴ rad, and a mimic no master value can keep inside
    /// its limits is refused by name.
    #[test]
    fn mimic_limits_narrow_their_masters_bounds() {
        // b = 2a − 0.5 inside [−1, 1]: a in [−0.25, 0.75].
        let (lower, upper) = bounds_of(2.0, -0.5, -1.0, 1.0).unwrap();
        assert!((lower[0] + 0.25).abs() < 1e-12 && (upper[0] - 0.75).abs() < 1e-12);
        assert_eq!((lower[1], upper[1]), (-1e4, 1e4));
        // b = −4a + 1 inside [0, 2]: a in [−0.25, 0.25].
        let (lower, upper) = bounds_of(-4.0, 1.0, 0.0, 2.0).unwrap();
        assert!((lower[0] + 0.25).abs() < 1e-12 && (upper[0] - 0.25).abs() < 1e-12);
        // A mimic wider than its master leaves the master's own limits.
        let (lower, upper) = bounds_of(0.5, 0.0, -1.0, 1.0).unwrap();
        assert_eq!((lower[0], upper[0]), (-1.0, 1.0));
        // Ratio 0 holds b at its offset: inside its limits, or refused.
        assert!(bounds_of(0.0, 0.5, 0.0, 1.0).is_ok());
        let err = bounds_of(0.0, 1.5, 0.0, 1.0).unwrap_err().to_string();
        assert!(err.contains("jb"), "{err}");
        // b = a + 5 can never be inside [0, 1].
        let err = bounds_of(1.0, 5.0, 0.0, 1.0).unwrap_err().to_string();
        assert!(err.contains("jb") && err.contains("ja"), "{err}");
    }

    /// The damping update's model: `−gᵀd − ½ dᵀHd`, worked out by hand.
    #[test]
    fn the_predicted_decrease_is_the_quadratic_models() {
        let mut r = two_joints();
        r.scratch.gradient.copy_from_slice(&[1.0, -2.0]);
        r.scratch.hessian.copy_from_slice(&[2.0, 0.5, 0.5, 3.0]);
        // d = (0.2, −0.3): gᵀd = 0.8, dᵀHd = 0.08 − 0.06 + 0.27 = 0.29.
        let got = r.predicted_decrease(&[0.1, 0.2], &[0.3, -0.1]);
        assert!((got - (-0.8 - 0.145)).abs() < 1e-12, "{got}");
        // A coordinate that does not move adds nothing: d = (0, −0.3).
        let got = r.predicted_decrease(&[0.1, 0.2], &[0.1, -0.1]);
        assert!((got - (-0.6 - 0.5 * 0.27)).abs() < 1e-12, "{got}");
    }

    /// The Allegro hand under `config` (vector, DexPilot, or a position
    /// config on its four tips), from the crate's test data.
    fn allegro(config: &str) -> Retargeter {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let hands = root.join("../kinematics/tests/data/hands");
        let config = match config {
            "position" => RetargetConfig::from_yaml_str(
                "retargeting:\n  type: position\n  urdf_path: allegro_hand/allegro_hand_right.urdf\n  \
                 target_link_names: [link_15.0_tip, link_3.0_tip, link_7.0_tip, link_11.0_tip]\n  \
                 target_link_human_indices: [4, 8, 12, 16]\n",
                &hands,
            ),
            name => RetargetConfig::from_file(
                root.join(format!("tests/data/configs/{name}.yml")),
                &hands,
            ),
        };
        Retargeter::new(&config.unwrap()).unwrap()
    }

    /// The gradient the solver steps on is the objective's: central
    /// differences at points in both zones of the Huber loss, for each
    /// objective, DexPilot's pinch included.
    #[test]
    fn the_gradient_is_the_objectives() {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/data/human_hand_right_a.csv"),
        )
        .unwrap();
        let row: Vec<f64> = text
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        let mut points = *HandKeypoints::from_slice(&row).unwrap().points();
        let open = HandKeypoints::from_points(points);
        // The thumb tip 1 cm from the index tip: a DexPilot pinch.
        points[4] = points[8] + Vector3::new(0.0, 0.01, 0.0);
        let pinch = HandKeypoints::from_points(points);
        for config in [
            "allegro_hand_right",
            "position",
            "allegro_hand_right_dexpilot",
        ] {
            for hand in [&open, &pinch] {
                let mut r = allegro(config);
                r.set_targets(hand, true);
                let m = r.solved.len();
                // A point away from the start, inside the bounds.
                let x: Vec<f64> = (0..m)
                    .map(|i| {
                        let (lo, hi) = (r.lower[i], r.upper[i]);
                        lo + (hi - lo) * (0.3 + 0.4 * ((i * 7 % 5) as f64 / 5.0))
                    })
                    .collect();
                r.evaluate(&x).unwrap();
                r.linearise(&x).unwrap();
                let g = r.scratch.gradient.clone();
                let h = 1e-6;
                for i in 0..m {
                    let (mut up, mut down) = (x.clone(), x.clone());
                    up[i] += h;
                    down[i] -= h;
                    let numeric =
                        (r.evaluate(&up).unwrap() - r.evaluate(&down).unwrap()) / (2.0 * h);
                    assert!(
                        (g[i] - numeric).abs() <= 1e-6 * (1.0 + numeric.abs()),
                        "{config}, variable {i}: {} against {numeric}",
                        g[i]
                    );
                }
                assert!(
                    g.iter().any(|v| v.abs() > 1e-4),
                    "{config}: a flat point tests nothing"
                );
            }
        }
    }
}
