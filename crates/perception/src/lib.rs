//! Point-cloud perception for grasping, for phalanx: the vision half of
//! the soft hand (section IV-B).
//!
//! | item | what | paper |
//! | --- | --- | --- |
//! | [`PointCloud`] | points with optional normals and colours; non-finite points dropped and counted; crop, select, transform, merge, voxel down-sampling, statistical outlier removal, PCA normals facing the sensor | section IV-B of the soft-hand paper |
//! | [`PointCloud::read_ply`], [`PointCloud::write_ply`], [`PointCloud::read_xyz`] | PLY (ASCII, binary little-endian) and XYZ text, bounded by the data read | |
//! | [`Neighbours`] | k nearest and radius queries on a static k-d tree | |
//! | [`Dbscan`], [`euclidean_clusters`] | DBSCAN on a grid of ε/√3 cells with the soft-hand paper's ε = 0.025 m and 225 points as defaults, noise labelled; connected components | section IV-B of the soft-hand paper |
//! | [`Ransac`], [`Plane`] | the table plane by RANSAC, refined by least squares | section IV-B of the soft-hand paper |
//! | [`HandEye`] | hand–eye calibration `AX = XB`, eye in hand or eye to hand: Tsai–Lenz or Park–Martin, linear translation, Levenberg–Marquardt refinement, residual report | Eq. (21)-(22) of the soft-hand paper (its A and B swapped, see the module) |
//! | [`PointCloud::fpfh`], [`GlobalRegistration`] | FPFH features and RANSAC over their mutual matches: the initial alignment before ICP | section IV-B of the soft-hand paper |
//! | [`Icp`] | ICP point to point (Eq. 23, closed form per iteration) and point to plane, gated correspondences, a report of fitness, inlier RMSE, iterations and status | Eq. (23) of the soft-hand paper |
//! | [`TableTopMerge`] | two calibrated views of a table top merged: tables made to coincide, object-only point-to-plane ICP coarse to fine, a check on the objects ([`MergeStatus`]) | section IV-B of the soft-hand paper |
//! | [`Aabb`], [`Obb`] | axis-aligned, PCA and minimum boxes (exact among boxes with an axis along a given direction), sides trimmed of noise tails | section IV-C of the soft-hand paper |
//! | [`TableTopPipeline`] | two calibrated views to one box per object: merge, table removal, DBSCAN, boxes standing on the table | section IV-B of the soft-hand paper |
//! | [`Scene`], [`DepthCamera`] | synthetic table tops seen by pinhole depth cameras with range-squared noise, dropout and occlusion, with ground truth | Fig. 15(c) of the soft-hand paper |
//!
//! Units: metres for positions and distances.
//!
//! **Bad input.** Every function returns an error naming the value or a
//! finite result: non-finite points are dropped (and counted) when a cloud
//! is built, grids refuse cell counts past 2²¹ per axis, and every loop is
//! bounded by the points it visits or an iteration cap.
//!
//! # Example
//!
//! Two depth cameras over the synthetic table top; the pipeline merges
//! their views, removes the table and boxes each object.
//!
//! ```
//! use phalanx_math::na::Point3;
//! use phalanx_perception::{DepthCamera, DepthView, Scene, TableTopPipeline};
//!
//! let scene = Scene::table_top();
//! let eyes = [Point3::new(0.05, -0.7, 0.55), Point3::new(0.45, 0.5, 0.6)];
//! let mut clouds = Vec::new();
//! for (k, eye) in eyes.iter().enumerate() {
//!     let pose = DepthCamera::look_at(*eye, Point3::origin())?;
//!     let camera = DepthCamera { width: 480, height: 360, focal: 433.0, ..DepthCamera::vga(pose) };
//!     // Rendered in the camera's frame, moved into the table's.
//!     clouds.push(scene.render(&camera, k as u64)?.cloud.transform(&pose));
//! }
//! let view = |k: usize| DepthView { cloud: &clouds[k], eye: eyes[k] };
//! let found = TableTopPipeline::default().run(view(0), view(1))?;
//! assert_eq!(found.boxes.len(), scene.objects.len());
//! assert!(found.table.normal.z > 0.999);
//! # Ok::<(), phalanx_perception::Error>(())
//! ```

#![deny(missing_docs)]

mod bbox;
mod cloud;
mod cluster;
mod error;
mod features;
mod grid;
mod handeye;
mod icp;
mod kdtree;
mod merge;
mod neighbours;
mod pipeline;
mod plane;
mod ply;
mod rigid;
mod scene;

pub use bbox::{Aabb, Obb};
pub use cloud::{MAX_POINTS, PointCloud};

/// Most iterations any iterative method here accepts (RANSAC hypotheses,
/// ICP steps): ten million, so that every loop ends in bounded time.
pub const MAX_ITERATIONS: usize = 10_000_000;

/// Refuses an iteration count of 0 or past [`MAX_ITERATIONS`].
pub(crate) fn check_iterations(name: &'static str, n: usize) -> Result<usize> {
    if n == 0 || n > MAX_ITERATIONS {
        return Err(Error::InvalidParameter {
            name,
            value: n as f64,
            reason: "must be 1 to 10 000 000",
        });
    }
    Ok(n)
}
pub use cluster::{Dbscan, Labels, SOFT_HAND_EPS, SOFT_HAND_MIN_POINTS, euclidean_clusters};
pub use error::{Error, Result};
pub use features::{FPFH_LEN, Fpfh, GlobalRegistration, GlobalReport};
pub use handeye::{HandEye, HandEyeReport, MAX_POSES, Method, Pairs, Setup, rigid};
pub use icp::{Icp, IcpMetric, IcpReport, IcpStatus};
pub use merge::{DepthView, MergeCheck, MergeReport, MergeStatus, TableTopMerge};
pub use neighbours::Neighbours;
pub use pipeline::{TableTopObjects, TableTopPipeline};
pub use plane::{Plane, PlaneFit, Ransac};
pub use ply::PlyEncoding;
pub use scene::{DepthCamera, MAX_PIXELS, Scene, SceneObject, Solid, View};
