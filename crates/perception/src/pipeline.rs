//! The vision pipeline of section IV-B of the soft-hand paper, from
//! two calibrated depth views of a table top to one box per object:
//! merge ([`TableTopMerge`] on down-sampled copies), table removal
//! (the merge's RANSAC fit of the table), segmentation ([`Dbscan`] with the soft-hand paper's
//! parameters on the points above the table) and a box per cluster
//! standing on the table ([`Obb::standing_on_trimmed`]). The grasp that a
//! box calls for is `phalanx_grasp::plan_grasp`'s business.

use crate::bbox::Obb;
use crate::cloud::PointCloud;
use crate::cluster::{Dbscan, Labels};
use crate::error::{Error, Result};
use crate::merge::{DepthView, MergeReport, MergeStatus, TableTopMerge};
use crate::plane::Plane;
use phalanx_math::na::Point3;

/// Settings of [`TableTopPipeline::run`].
#[derive(Debug, Clone, PartialEq)]
pub struct TableTopPipeline {
    /// Voxel size of the copies the merge registers, m.
    pub voxel: f64,
    /// The registration of the second view onto the first.
    pub merge: TableTopMerge,
    /// Points up to this height above the table are the table's, m.
    pub table_margin: f64,
    /// The segmentation of the points above the table.
    pub dbscan: Dbscan,
    /// Share of each object's points left out at each end of each box
    /// side ([`Obb::trimmed`]): the tails of depth noise.
    pub box_trim: f64,
}

impl Default for TableTopPipeline {
    /// 1 cm voxels for the merge, the table 4 mm thick, the soft-hand paper's DBSCAN,
    /// boxes trimmed by 0.2 %.
    ///
    /// The merge registers 1 cm voxels: within a few tenths of a
    /// millimetre of 5 mm ones on the views of `soft_hand_vision`, at a
    /// quarter of the time.
    fn default() -> Self {
        Self {
            voxel: 0.01,
            merge: TableTopMerge::default(),
            table_margin: 0.004,
            dbscan: Dbscan::default(),
            box_trim: 0.002,
        }
    }
}

/// What [`TableTopPipeline::run`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct TableTopObjects {
    /// The pose that took the second view onto the first, and how.
    pub merge: MergeReport,
    /// The table (the merge's fit in the first view), its normal towards
    /// the objects.
    pub table: Plane,
    /// The merged points above the table.
    pub points: PointCloud,
    /// For each of `points`, its index in the two views' points, the
    /// first view's first.
    pub source: Vec<usize>,
    /// The cluster of each of `points` (`None`: noise).
    pub labels: Labels,
    /// The box of each cluster, standing on the table.
    pub boxes: Vec<Obb>,
}

impl TableTopObjects {
    /// The indices into [`TableTopObjects::points`] of each cluster.
    pub fn members(&self) -> Vec<Vec<usize>> {
        self.labels.members()
    }
}

impl TableTopPipeline {
    /// Runs the pipeline on two views of one table top.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a voxel, margin or trim out of
    /// range; [`Error::MergeCheckFailed`] when the views do not merge
    /// (boxes from views that do not coincide would be wrong); as
    /// [`TableTopMerge::register`], [`Dbscan::run`] and
    /// [`Obb::standing_on_trimmed`] otherwise ([`Error::TooFewPoints`] for
    /// a view with nothing on its table).
    pub fn run(&self, first: DepthView<'_>, second: DepthView<'_>) -> Result<TableTopObjects> {
        phalanx_math::check::non_negative("table_margin", self.table_margin)?;
        phalanx_math::check::all_finite("eye", first.eye.iter().chain(second.eye.iter()))?;
        let a = first.cloud.voxel_down_sample(self.voxel)?;
        let b = second.cloud.voxel_down_sample(self.voxel)?;
        let merge = self.merge.register(
            DepthView {
                cloud: &a,
                eye: first.eye,
            },
            DepthView {
                cloud: &b,
                eye: second.eye,
            },
        )?;
        if merge.status != MergeStatus::Converged {
            return Err(Error::MergeCheckFailed(Box::new(merge)));
        }
        // The table the merge fitted in the first view; the points above
        // it picked view by view, so that only they are moved and copied.
        let table = merge.table;
        let above = |cloud: &PointCloud, table: &Plane| -> Vec<usize> {
            (0..cloud.len())
                .filter(|&i| table.distance(&cloud.points()[i]) > self.table_margin)
                .collect()
        };
        let (above_a, above_b) = (
            above(first.cloud, &table),
            above(second.cloud, &table.pulled_back(&merge.pose)),
        );
        let points = first
            .cloud
            .select(&above_a)
            .merge(&second.cloud.select(&above_b).transform(&merge.pose))?;
        let source: Vec<usize> = above_a
            .iter()
            .copied()
            .chain(above_b.iter().map(|&j| first.cloud.len() + j))
            .collect();
        if points.is_empty() {
            return Err(Error::TooFewPoints {
                what: "table-top pipeline (points above the table)",
                needed: 1,
                got: 0,
            });
        }
        let labels = self.dbscan.run(points.points())?;
        let boxes = labels
            .members()
            .iter()
            .map(|members| {
                let cluster: Vec<Point3<f64>> =
                    members.iter().map(|&i| points.points()[i]).collect();
                Obb::standing_on_trimmed(&cluster, &table, self.box_trim)
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(TableTopObjects {
            merge,
            table,
            points,
            source,
            labels,
            boxes,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::scene::{DepthCamera, Scene, Solid};
    use phalanx_math::na::{Isometry3, Vector3};

    #[test]
    fn two_slipped_views_give_one_box_per_object_of_the_right_size() {
        let scene = Scene::table_top();
        let eyes = [Point3::new(0.05, -0.7, 0.55), Point3::new(0.45, 0.5, 0.6)];
        let slip = Isometry3::new(
            Vector3::new(0.03, -0.03, 0.028),
            Vector3::new(0.0, 0.0, 10f64.to_radians()),
        );
        let clouds: Vec<PointCloud> = eyes
            .iter()
            .enumerate()
            .map(|(k, eye)| {
                let pose = DepthCamera::look_at(*eye, Point3::origin()).unwrap();
                let camera = DepthCamera {
                    // The soft-hand paper's 225 points need about this many pixels on
                    // the marker, the smallest object.
                    width: 480,
                    height: 360,
                    focal: 433.0,
                    ..DepthCamera::vga(pose)
                };
                let placed = if k == 1 { slip * pose } else { pose };
                scene
                    .render(&camera, 5 + k as u64)
                    .unwrap()
                    .cloud
                    .transform(&placed)
            })
            .collect();
        let view = |k: usize| DepthView {
            cloud: &clouds[k],
            eye: eyes[k],
        };
        let found = TableTopPipeline::default().run(view(0), view(1)).unwrap();
        let e = slip * found.merge.pose;
        assert!(e.translation.vector.norm() < 0.003 && e.rotation.angle() < 0.5f64.to_radians());
        assert!(found.table.normal.z > 0.999 && found.table.d.abs() < 0.002);
        assert_eq!(found.labels.clusters, scene.objects.len());
        // Each box holds one object's centre, and upright cylinders come
        // out within 4 mm of their diameter.
        for object in &scene.objects {
            let centre = object.pose * Point3::new(0.0, 0.0, 0.0);
            let holding: Vec<&Obb> = found
                .boxes
                .iter()
                .filter(|b| b.contains(&centre, 0.01))
                .collect();
            assert_eq!(holding.len(), 1, "{}", object.name);
            if let Solid::Cylinder { radius, .. } = object.shape
                && object.pose.rotation.angle() < 1e-9
            {
                let e = holding[0].extents();
                let width = e.x.min(e.y);
                assert!(
                    (width - 2.0 * radius).abs() < 0.004,
                    "{}: {width}",
                    object.name
                );
            }
        }
        assert_eq!(found.points.len(), found.source.len());
        assert!(found.source.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn views_that_do_not_merge_give_no_boxes() {
        // The second view 20 cm and 45° off: no box from views that do not
        // coincide, and the figures that say so.
        let scene = Scene::table_top();
        let eyes = [Point3::new(0.05, -0.7, 0.55), Point3::new(0.45, 0.5, 0.6)];
        let d = 0.2 / 3f64.sqrt();
        let slip = Isometry3::new(
            Vector3::new(d, -d, d),
            Vector3::new(0.0, 0.0, 45f64.to_radians()),
        );
        let clouds: Vec<PointCloud> = (0..2)
            .map(|k| {
                let pose = DepthCamera::look_at(eyes[k], Point3::origin()).unwrap();
                let camera = DepthCamera {
                    width: 240,
                    height: 180,
                    focal: 217.0,
                    ..DepthCamera::vga(pose)
                };
                let placed = if k == 1 { slip * pose } else { pose };
                scene
                    .render(&camera, 1 + k as u64)
                    .unwrap()
                    .cloud
                    .transform(&placed)
            })
            .collect();
        let e = TableTopPipeline::default()
            .run(
                DepthView {
                    cloud: &clouds[0],
                    eye: eyes[0],
                },
                DepthView {
                    cloud: &clouds[1],
                    eye: slip * eyes[1],
                },
            )
            .unwrap_err();
        let Error::MergeCheckFailed(report) = &e else {
            panic!("{e}");
        };
        let check = crate::MergeCheck::default();
        assert!(report.object_fitness < check.min_object_fitness, "{e}");
        assert!(e.to_string().starts_with("the views did not merge"), "{e}");
    }

    #[test]
    fn bad_settings_and_an_empty_table() {
        let empty = PointCloud::default();
        let view = DepthView {
            cloud: &empty,
            eye: Point3::origin(),
        };
        assert!(TableTopPipeline::default().run(view, view).is_err());
        let p = TableTopPipeline {
            table_margin: f64::NAN,
            ..TableTopPipeline::default()
        };
        assert!(p.run(view, view).is_err());
        let nan_eye = DepthView {
            eye: Point3::new(f64::NAN, 0.0, 0.0),
            ..view
        };
        assert!(TableTopPipeline::default().run(nan_eye, view).is_err());
    }
}
