//! Walls: infinite planes (one-sided half-space boundaries), solid axis-aligned boxes and the
//! inside of vertical cylinders (LAMMPS' `zcylinder`: a mould holding a triaxial specimen),
//! each with an optional prescribed translation velocity (a moving platen). Walls are infinitely
//! heavy: a sphere–wall contact uses the sphere's body mass as its effective mass.
//!
//! Rigid bodies made of spheres (a sphere-built platen, the lander disc) are bodies, not walls:
//! see [`super::body::Motion`].

use serde::{Deserialize, Serialize};

use super::Vec3;
use super::error::{DemError, DemResult, Lazy, require_finite_vec};
use super::material::MaterialId;

/// Geometry of a wall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum WallShape {
    /// The plane through `point_m` with unit `normal` pointing into the region the grains
    /// occupy. Grains touch it from the normal's side only.
    Plane {
        /// A point of the plane, m.
        point_m: Vec3,
        /// Unit normal into the granular region.
        normal: Vec3,
    },
    /// A solid axis-aligned box, grains outside it.
    Cuboid {
        /// Centre, m.
        center_m: Vec3,
        /// Half side lengths, m.
        half_extents_m: Vec3,
    },
    /// The inside of an infinitely tall cylinder about the vertical line through `axis_m`:
    /// grains within radius `radius_m` of the axis.
    ZCylinder {
        /// A point of the axis, m (its z is irrelevant).
        axis_m: Vec3,
        /// Inner radius, m.
        radius_m: f64,
    },
}

/// A wall with its material and prescribed velocity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Name used in messages and force reports.
    pub name: String,
    /// Geometry.
    pub shape: WallShape,
    /// Contact material.
    pub material: MaterialId,
    /// Prescribed translation velocity, m/s (zero for a fixed wall).
    pub velocity_mps: Vec3,
}

impl Wall {
    /// A fixed plane.
    pub fn plane(name: &str, point_m: Vec3, normal: Vec3, material: MaterialId) -> Self {
        Wall {
            name: name.into(),
            shape: WallShape::Plane {
                point_m,
                normal: normal.normalize(),
            },
            material,
            velocity_mps: Vec3::zeros(),
        }
    }

    /// A fixed solid box.
    pub fn cuboid(name: &str, center_m: Vec3, half_extents_m: Vec3, material: MaterialId) -> Self {
        Wall {
            name: name.into(),
            shape: WallShape::Cuboid {
                center_m,
                half_extents_m,
            },
            material,
            velocity_mps: Vec3::zeros(),
        }
    }

    /// A fixed vertical cylinder holding grains inside it.
    pub fn z_cylinder(name: &str, axis_m: Vec3, radius_m: f64, material: MaterialId) -> Self {
        Wall {
            name: name.into(),
            shape: WallShape::ZCylinder { axis_m, radius_m },
            material,
            velocity_mps: Vec3::zeros(),
        }
    }

    /// The inward planes of an axis-aligned container `[lo, hi]`: floor, four sides and,
    /// unless `open_top`, a lid.
    pub fn container(lo: Vec3, hi: Vec3, open_top: bool, material: MaterialId) -> Vec<Wall> {
        let mut w = vec![
            Wall::plane("floor", lo, Vec3::z(), material),
            Wall::plane("x_min", lo, Vec3::x(), material),
            Wall::plane("x_max", hi, -Vec3::x(), material),
            Wall::plane("y_min", lo, Vec3::y(), material),
            Wall::plane("y_max", hi, -Vec3::y(), material),
        ];
        if !open_top {
            w.push(Wall::plane("lid", hi, -Vec3::z(), material));
        }
        w
    }

    /// Checks the geometry.
    pub fn validate(&self) -> DemResult<()> {
        let p = |f: &str| format!("wall[{}].{f}", self.name);
        require_finite_vec(Lazy(|| p("velocity_mps")), &self.velocity_mps)?;
        match &self.shape {
            WallShape::Plane { point_m, normal } => {
                require_finite_vec(Lazy(|| p("point_m")), point_m)?;
                require_finite_vec(Lazy(|| p("normal")), normal)?;
                if (normal.norm() - 1.0).abs() > 1e-9 {
                    return Err(DemError::InvalidParameter {
                        name: p("normal"),
                        value: normal.norm(),
                        requirement: "normal must be a unit vector".into(),
                    });
                }
            }
            WallShape::Cuboid {
                center_m,
                half_extents_m,
            } => {
                require_finite_vec(Lazy(|| p("center_m")), center_m)?;
                for (a, h) in ["x", "y", "z"].iter().zip(half_extents_m.iter()) {
                    super::error::require_positive(format!("{}.{a}", p("half_extents_m")), *h)?;
                }
            }
            WallShape::ZCylinder { axis_m, radius_m } => {
                require_finite_vec(Lazy(|| p("axis_m")), axis_m)?;
                super::error::require_positive(p("radius_m"), *radius_m)?;
            }
        }
        Ok(())
    }

    /// Distance from the wall surface to `x` and the unit normal from the wall towards `x`
    /// (the nearest surface point is `x − n·d`). Negative `d` means `x` is inside the wall.
    #[inline(always)]
    pub fn distance(&self, x: &Vec3) -> (f64, Vec3) {
        match &self.shape {
            WallShape::Plane { point_m, normal } => ((x - point_m).dot(normal), *normal),
            WallShape::Cuboid {
                center_m,
                half_extents_m,
            } => {
                let rel = x - center_m;
                let q = rel.zip_map(half_extents_m, |r, h| r.clamp(-h, h));
                let diff = rel - q;
                let d2 = diff.norm_squared();
                if d2 > 0.0 {
                    let d = d2.sqrt();
                    (d, diff / d)
                } else {
                    // Centre inside the box: leave through the nearest face.
                    let mut best = (f64::INFINITY, Vec3::zeros());
                    for a in 0..3 {
                        let to_hi = half_extents_m[a] - rel[a];
                        let to_lo = rel[a] + half_extents_m[a];
                        let mut e = Vec3::zeros();
                        if to_hi < best.0 {
                            e[a] = 1.0;
                            best = (to_hi, e);
                        }
                        if to_lo < best.0 {
                            let mut e2 = Vec3::zeros();
                            e2[a] = -1.0;
                            best = (to_lo, e2);
                        }
                    }
                    (-best.0, best.1)
                }
            }
            WallShape::ZCylinder { axis_m, radius_m } => {
                // d = R − ρ, the normal pointing from the wall towards the axis.
                let (dx, dy) = (x.x - axis_m.x, x.y - axis_m.y);
                let rho = (dx * dx + dy * dy).sqrt();
                if rho > 0.0 {
                    (radius_m - rho, Vec3::new(-dx / rho, -dy / rho, 0.0))
                } else {
                    (*radius_m, Vec3::x())
                }
            }
        }
    }

    /// Moves the wall by its prescribed velocity over `dt_s`.
    pub fn advance(&mut self, dt_s: f64) {
        let dx = self.velocity_mps * dt_s;
        match &mut self.shape {
            WallShape::Plane { point_m, .. } => *point_m += dx,
            WallShape::Cuboid { center_m, .. } => *center_m += dx,
            WallShape::ZCylinder { axis_m, .. } => *axis_m += dx,
        }
    }
}
