//! Synthetic table-top scenes seen by depth cameras, with ground truth:
//! what the tests and the `soft_hand_vision` example feed the pipeline of
//! section IV-B of the soft-hand paper.
//!
//! A scene is a rectangular table top (the plane `z = 0` of the world,
//! `z` up) and objects standing on it or held over it. A [`DepthCamera`]
//! casts one ray per pixel through a pinhole model and keeps the nearest
//! hit; depth noise grows with the square of the range, as a structured
//! light or stereo camera's does, some pixels return nothing, and objects
//! hide what is behind them. Every random draw comes from a seed.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use phalanx_math::SplitMix64;
use phalanx_math::na::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// An object's shape in its own frame (`z` up, the base at `z = 0` for
/// the upright ones; the box and the sphere are centred).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solid {
    /// A box of these edge lengths, centred.
    Box {
        /// Edges along x, y, z, m.
        size: Vector3<f64>,
    },
    /// A capped cylinder along z from 0 to `height`.
    Cylinder {
        /// m.
        radius: f64,
        /// m.
        height: f64,
    },
    /// A sphere, centred.
    Sphere {
        /// m.
        radius: f64,
    },
    /// A bottle: a body cylinder and a narrower neck on top of it.
    Bottle {
        /// Body radius, m.
        radius: f64,
        /// Body height, m.
        height: f64,
        /// Neck radius, m.
        neck_radius: f64,
        /// Neck height, m.
        neck_height: f64,
    },
}

/// An object of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// Name, for reports.
    pub name: String,
    /// Its solid, in the object frame.
    pub shape: Solid,
    /// Pose of the object frame in the world.
    pub pose: Isometry3<f64>,
}

/// A table top and objects.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Half the table's extent along x and y, m; its top is `z = 0`.
    pub table_half: [f64; 2],
    /// The objects.
    pub objects: Vec<SceneObject>,
}

/// A pinhole depth camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthCamera {
    /// Pixels across and down.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// Focal length in pixels.
    pub focal: f64,
    /// The camera's pose in the world (it looks along its own `+z`, `x`
    /// right, `y` down).
    pub pose: Isometry3<f64>,
    /// Depth noise: standard deviation `noise · range²`, 1/m.
    pub noise: f64,
    /// Share of pixels that return nothing (0..1).
    pub dropout: f64,
    /// Share of pixels that return a wrong depth (0..1), drawn uniformly
    /// between 0.1 m and `max_range` along the pixel's ray: the flying
    /// pixels a real camera gives at edges and on dark or shiny surfaces.
    pub flying: f64,
    /// Farthest range returned, m.
    pub max_range: f64,
}

/// Most pixels a camera renders: 4096 × 4096.
pub const MAX_PIXELS: usize = 4096 * 4096;

impl DepthCamera {
    /// A 640 × 480 camera with a 58° horizontal field of view (focal 578
    /// px), 1.5 mm of noise at 1 m, 2 % dropout, no flying pixels, 3 m
    /// range, at `pose`.
    pub fn vga(pose: Isometry3<f64>) -> Self {
        Self {
            width: 640,
            height: 480,
            focal: 578.0,
            pose,
            noise: 0.0015,
            dropout: 0.02,
            flying: 0.0,
            max_range: 3.0,
        }
    }

    /// A camera at `eye` looking at `target`, with the world's `z` up in
    /// its image (the camera's `y` points down the image).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] when `eye` and `target` coincide or the
    /// view is straight up or down.
    pub fn look_at(eye: Point3<f64>, target: Point3<f64>) -> Result<Isometry3<f64>> {
        let forward = (target - eye)
            .try_normalize(1e-9)
            .ok_or(Error::InvalidParameter {
                name: "eye",
                value: 0.0,
                reason: "the camera and its target coincide",
            })?;
        let right =
            forward
                .cross(&Vector3::z())
                .try_normalize(1e-9)
                .ok_or(Error::InvalidParameter {
                    name: "target",
                    value: 0.0,
                    reason: "a view straight up or down has no image up; tilt it",
                })?;
        let down = forward.cross(&right);
        let rotation = phalanx_math::na::Rotation3::from_basis_unchecked(&[right, down, forward]);
        Ok(Isometry3::from_parts(
            Translation3::from(eye.coords),
            UnitQuaternion::from_rotation_matrix(&rotation),
        ))
    }
}

/// One rendered view.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// The points, in the camera frame (as a sensor gives them).
    pub cloud: PointCloud,
    /// What each point lies on: an object index, or `None` for the table.
    pub truth: Vec<Option<usize>>,
    /// The camera's pose in the world.
    pub camera: Isometry3<f64>,
}

/// Nearest positive ray parameter of a ray against a shape, in the
/// shape's frame.
fn hit(shape: &Solid, o: &Point3<f64>, d: &Vector3<f64>) -> Option<f64> {
    match *shape {
        Solid::Box { size } => hit_box(o, d, &(-size / 2.0), &(size / 2.0)),
        Solid::Sphere { radius } => {
            let b = o.coords.dot(d);
            let c = o.coords.norm_squared() - radius * radius;
            let disc = b * b - c;
            if disc < 0.0 {
                return None;
            }
            let s = disc.sqrt();
            [-b - s, -b + s].into_iter().find(|&t| t > 1e-9)
        }
        Solid::Cylinder { radius, height } => hit_cylinder(o, d, radius, 0.0, height),
        Solid::Bottle {
            radius,
            height,
            neck_radius,
            neck_height,
        } => {
            let body = hit_cylinder(o, d, radius, 0.0, height);
            let neck = hit_cylinder(o, d, neck_radius, height, height + neck_height);
            match (body, neck) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            }
        }
    }
}

fn hit_box(o: &Point3<f64>, d: &Vector3<f64>, lo: &Vector3<f64>, hi: &Vector3<f64>) -> Option<f64> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..3 {
        if d[k].abs() < 1e-15 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return None;
            }
            continue;
        }
        let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    if t0 > t1 {
        return None;
    }
    [t0, t1].into_iter().find(|&t| t > 1e-9)
}

/// A capped cylinder about z between `z0` and `z1`.
fn hit_cylinder(o: &Point3<f64>, d: &Vector3<f64>, r: f64, z0: f64, z1: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    let mut keep = |t: f64| {
        if t > 1e-9 && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    };
    let a = d.x * d.x + d.y * d.y;
    if a > 1e-18 {
        let b = o.x * d.x + o.y * d.y;
        let c = o.x * o.x + o.y * o.y - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            for t in [(-b - disc.sqrt()) / a, (-b + disc.sqrt()) / a] {
                let z = o.z + t * d.z;
                if (z0..=z1).contains(&z) {
                    keep(t);
                }
            }
        }
    }
    if d.z.abs() > 1e-15 {
        for zc in [z0, z1] {
            let t = (zc - o.z) / d.z;
            let p = o + t * d;
            if p.x * p.x + p.y * p.y <= r * r {
                keep(t);
            }
        }
    }
    best
}

impl Scene {
    /// A table of 1.2 × 0.8 m with the objects of Fig. 15(c) of the soft-hand paper as
    /// far as its text describes them, and a few more the hand cannot
    /// hold: the red chip can (75.6 mm across), a red jello box and a
    /// tennis ball (grasped from above, pinch), a bottle, a cylinder
    /// leaning on a cable, a small box, a 12 mm marker standing on its cap
    /// (too thin) and a
    /// 120 mm drum (too wide).
    pub fn table_top() -> Self {
        let upright = |x: f64, y: f64, yaw: f64| {
            Isometry3::from_parts(
                Translation3::new(x, y, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            )
        };
        let object = |name: &str, shape, pose| SceneObject {
            name: name.to_string(),
            shape,
            pose,
        };
        Self {
            table_half: [0.6, 0.4],
            objects: vec![
                object(
                    "red chip",
                    Solid::Cylinder {
                        radius: 0.0378,
                        height: 0.16,
                    },
                    upright(-0.25, -0.15, 0.0),
                ),
                object(
                    "jello box",
                    Solid::Box {
                        size: Vector3::new(0.09, 0.035, 0.075),
                    },
                    upright(0.0, -0.2, 0.4) * Isometry3::translation(0.0, 0.0, 0.0375),
                ),
                object(
                    "tennis ball",
                    Solid::Sphere { radius: 0.033 },
                    Isometry3::translation(0.25, -0.15, 0.033),
                ),
                object(
                    "bottle",
                    Solid::Bottle {
                        radius: 0.03,
                        height: 0.16,
                        neck_radius: 0.013,
                        neck_height: 0.05,
                    },
                    upright(-0.25, 0.15, 0.0),
                ),
                object(
                    "leaning can",
                    Solid::Cylinder {
                        radius: 0.03,
                        height: 0.12,
                    },
                    upright(0.0, 0.15, 0.0) * Isometry3::rotation(Vector3::new(0.3, 0.0, 0.0)),
                ),
                object(
                    "small box",
                    Solid::Box {
                        size: Vector3::new(0.06, 0.05, 0.04),
                    },
                    upright(0.25, 0.15, -0.6) * Isometry3::translation(0.0, 0.0, 0.02),
                ),
                object(
                    "marker",
                    Solid::Cylinder {
                        radius: 0.006,
                        height: 0.14,
                    },
                    upright(0.12, 0.0, 0.0),
                ),
                object(
                    "drum",
                    Solid::Cylinder {
                        radius: 0.06,
                        height: 0.1,
                    },
                    upright(-0.1, 0.0, 0.0),
                ),
            ],
        }
    }

    /// Renders the scene from `camera` with the random draws of `seed`.
    ///
    /// # Errors
    ///
    /// [`Error::TooLarge`] past [`MAX_PIXELS`]; [`Error::InvalidParameter`]
    /// for a focal length, range or noise that is not positive and finite
    /// or a dropout outside 0..1.
    pub fn render(&self, camera: &DepthCamera, seed: u64) -> Result<View> {
        let pixels =
            phalanx_math::check::size("pixels", &[camera.width, camera.height], MAX_PIXELS)?;
        phalanx_math::check::positive("focal", camera.focal)?;
        phalanx_math::check::positive("max_range", camera.max_range)?;
        phalanx_math::check::non_negative("noise", camera.noise)?;
        phalanx_math::check::in_range("dropout", camera.dropout, (0.0, 1.0), "must lie in 0..1")?;
        phalanx_math::check::in_range("flying", camera.flying, (0.0, 1.0), "must lie in 0..1")?;
        let mut rng = SplitMix64::new(seed);
        let origin = Point3::from(camera.pose.translation.vector);
        let inverse: Vec<Isometry3<f64>> = self.objects.iter().map(|o| o.pose.inverse()).collect();
        let (cx, cy) = (camera.width as f64 / 2.0, camera.height as f64 / 2.0);
        let mut points = Vec::with_capacity(pixels);
        let mut truth = Vec::with_capacity(pixels);
        for v in 0..camera.height {
            for u in 0..camera.width {
                let ray_cam = Vector3::new(
                    (u as f64 + 0.5 - cx) / camera.focal,
                    (v as f64 + 0.5 - cy) / camera.focal,
                    1.0,
                );
                let dir = camera.pose.rotation * ray_cam.normalize();
                // The table top.
                let mut nearest: Option<(f64, Option<usize>)> = None;
                if dir.z.abs() > 1e-12 {
                    let t = -origin.z / dir.z;
                    let p = origin + t * dir;
                    if t > 0.0 && p.x.abs() <= self.table_half[0] && p.y.abs() <= self.table_half[1]
                    {
                        nearest = Some((t, None));
                    }
                }
                for (k, (o, inv)) in self.objects.iter().zip(&inverse).enumerate() {
                    if let Some(t) = hit(&o.shape, &(inv * origin), &(inv.rotation * dir))
                        && nearest.is_none_or(|n| t < n.0)
                    {
                        nearest = Some((t, Some(k)));
                    }
                }
                let Some((t, what)) = nearest else { continue };
                let dropped = rng.uniform() <= camera.dropout;
                let noise = rng.gaussian() * camera.noise * t * t;
                // Drawn for every pixel of a camera with flying pixels, and
                // never otherwise: views without them stay as they were.
                let flies = camera.flying > 0.0 && rng.uniform() < camera.flying;
                let wrong = if camera.flying > 0.0 {
                    0.1 + rng.uniform() * (camera.max_range - 0.1).max(0.0)
                } else {
                    0.0
                };
                if dropped || t > camera.max_range {
                    continue;
                }
                let range = if flies { wrong } else { t + noise };
                // In the camera frame, along the ray.
                let p_cam = Point3::from(ray_cam.normalize() * range);
                points.push(p_cam);
                truth.push(what);
            }
        }
        let (cloud, _) = PointCloud::from_points(points);
        Ok(View {
            cloud,
            truth,
            camera: camera.pose,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn small(pose: Isometry3<f64>) -> DepthCamera {
        DepthCamera {
            width: 160,
            height: 120,
            focal: 145.0,
            noise: 0.0,
            dropout: 0.0,
            ..DepthCamera::vga(pose)
        }
    }

    #[test]
    fn points_lie_on_the_surfaces_they_are_labelled_with() {
        let scene = Scene::table_top();
        let pose =
            DepthCamera::look_at(Point3::new(0.0, -0.7, 0.6), Point3::new(0.0, 0.0, 0.0)).unwrap();
        let view = scene.render(&small(pose), 1).unwrap();
        assert!(view.cloud.len() > 10_000);
        let mut seen = vec![0usize; scene.objects.len()];
        for (p, what) in view.cloud.points().iter().zip(&view.truth) {
            let w = view.camera * p;
            match what {
                None => assert!(w.z.abs() < 1e-9, "{w:?}"),
                Some(k) => {
                    seen[*k] += 1;
                    let local = scene.objects[*k].pose.inverse() * w;
                    let on = match scene.objects[*k].shape {
                        Solid::Sphere { radius } => (local.coords.norm() - radius).abs() < 1e-9,
                        Solid::Box { size } => {
                            (0..3).any(|a| (local[a].abs() - size[a] / 2.0).abs() < 1e-9)
                        }
                        Solid::Cylinder { radius, height } => {
                            (local.xy().coords.norm() - radius).abs() < 1e-9
                                || local.z.abs() < 1e-9
                                || (local.z - height).abs() < 1e-9
                        }
                        Solid::Bottle { .. } => true,
                    };
                    assert!(on, "{}: {local:?}", scene.objects[*k].name);
                }
            }
        }
        assert!(seen.iter().filter(|&&n| n > 0).count() >= 6, "{seen:?}");
    }

    #[test]
    fn noise_dropout_and_limits() {
        let scene = Scene::table_top();
        let pose = DepthCamera::look_at(Point3::new(0.5, -0.5, 0.5), Point3::origin()).unwrap();
        let clean = scene.render(&small(pose), 2).unwrap();
        let noisy = scene
            .render(
                &DepthCamera {
                    noise: 0.002,
                    dropout: 0.3,
                    ..small(pose)
                },
                2,
            )
            .unwrap();
        let ratio = noisy.cloud.len() as f64 / clean.cloud.len() as f64;
        assert!((0.65..0.75).contains(&ratio), "{ratio}");
        assert_eq!(scene.render(&small(pose), 2).unwrap(), clean); // seeded
        assert!(
            scene
                .render(
                    &DepthCamera {
                        width: 5000,
                        height: 5000,
                        ..small(pose)
                    },
                    0
                )
                .is_err()
        );
        assert!(
            scene
                .render(
                    &DepthCamera {
                        dropout: 2.0,
                        ..small(pose)
                    },
                    0
                )
                .is_err()
        );
        assert!(DepthCamera::look_at(Point3::origin(), Point3::origin()).is_err());
        assert!(DepthCamera::look_at(Point3::new(0.0, 0.0, 1.0), Point3::origin()).is_err());
    }
}
