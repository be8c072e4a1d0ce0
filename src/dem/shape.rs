//! Clump templates (rigid unions of spheres) and their mass properties.
//!
//! The mass, centre of mass and inertia tensor of a clump are those of the **union** of its
//! spheres. Summing the spheres would count every overlap twice, so the union is integrated
//! numerically: along every column of a fine (x, y) grid the spheres' chords are merged into
//! disjoint z-intervals, which are integrated exactly (∫dz, ∫z dz, ∫z² dz); the grid sum is a
//! midpoint rule in x and y. A single sphere uses the closed form.
//!
//! Templates are stored at unit circumscribed radius (R1 = 1) and scaled: volume ∝ R1³,
//! inertia ∝ ρ·R1⁵, so the integration runs once per template, not once per grain.

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion};
use serde::{Deserialize, Serialize};

use super::Vec3;
use super::error::{DemError, DemResult, require_finite, require_positive};

/// One sphere of a template, in the template's own units and frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemplateSphere {
    /// Centre `[x, y, z]`.
    pub center: [f64; 3],
    /// Radius (> 0).
    pub radius: f64,
}

/// A clump shape as written in data (`config/shapes.yaml`): the base sphere first, then the
/// corner spheres. Units are arbitrary: the template is rescaled so that its circumscribed
/// radius about the base sphere's centre, `max |c_i - c_0| + r_i`, is 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClumpTemplate {
    /// Shape name, e.g. `angular`.
    pub name: String,
    /// What the shape stands for.
    #[serde(default)]
    pub description: String,
    /// Base sphere first, then corner spheres.
    pub spheres: Vec<TemplateSphere>,
}

/// A set of templates, as in `config/shapes.yaml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeLibrary {
    /// The templates, by name.
    pub shapes: Vec<ClumpTemplate>,
}

/// The paper's four grain templates (angular, sub-angular, elongated, sub-rounded).
pub const DEFAULT_SHAPES_YAML: &str = include_str!("../../config/shapes.yaml");

impl ShapeLibrary {
    /// Parses a shape library from YAML and validates every template.
    pub fn from_yaml(text: &str) -> DemResult<Self> {
        let lib: ShapeLibrary = serde_saphyr::from_str(text)
            .map_err(|e| DemError::InvalidModel(format!("shape library: {e}")))?;
        for t in &lib.shapes {
            t.unit_shape()?;
        }
        Ok(lib)
    }

    /// The four templates of the paper, from the embedded `config/shapes.yaml`.
    pub fn paper() -> Self {
        Self::from_yaml(DEFAULT_SHAPES_YAML).expect("embedded config/shapes.yaml is valid")
    }

    /// A template by name.
    pub fn get(&self, name: &str) -> Option<&ClumpTemplate> {
        self.shapes.iter().find(|t| t.name == name)
    }
}

/// Volume, centre and inertia of a union of spheres, per unit density.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnionMassProperties {
    /// Volume, m³ (in the units of the input).
    pub volume: f64,
    /// Centroid.
    pub centroid: Vec3,
    /// Inertia tensor about the centroid, per unit density (∫ρ(r²I − r rᵀ) dV with ρ = 1).
    pub inertia_per_density: Matrix3<f64>,
}

/// Integrates the union of `spheres` (centre, radius) with `columns`² grid columns.
///
/// Error: the midpoint rule in (x, y) on chord lengths, which behave like sqrt(r² − ρ²) at
/// each rim; with 1024 columns per side the relative error of volume and inertia is ≲ 1e-5.
pub fn union_mass_properties(spheres: &[(Vec3, f64)], columns: usize) -> UnionMassProperties {
    if spheres.len() == 1 {
        let (c, r) = spheres[0];
        let v = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        return UnionMassProperties {
            volume: v,
            centroid: c,
            inertia_per_density: Matrix3::identity() * (0.4 * v * r * r),
        };
    }
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for (c, r) in spheres {
        lo = lo.inf(&(c - Vec3::repeat(*r)));
        hi = hi.sup(&(c + Vec3::repeat(*r)));
    }
    let n = columns.max(16);
    let (dx, dy) = ((hi.x - lo.x) / n as f64, (hi.y - lo.y) / n as f64);
    let area = dx * dy;
    // Raw moments: V, ∫x, ∫y, ∫z, ∫x², ∫y², ∫z², ∫xy, ∫xz, ∫yz.
    let mut m = [0.0f64; 10];
    let mut intervals: Vec<(f64, f64)> = Vec::with_capacity(spheres.len());
    for ix in 0..n {
        let x = lo.x + (ix as f64 + 0.5) * dx;
        // Spheres whose x-extent covers this column row.
        for iy in 0..n {
            let y = lo.y + (iy as f64 + 0.5) * dy;
            intervals.clear();
            for (c, r) in spheres {
                let rho2 = (x - c.x).powi(2) + (y - c.y).powi(2);
                if rho2 < r * r {
                    let h = (r * r - rho2).sqrt();
                    intervals.push((c.z - h, c.z + h));
                }
            }
            if intervals.is_empty() {
                continue;
            }
            intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (mut z0, mut z1) = intervals[0];
            let mut emit = |z0: f64, z1: f64| {
                let l = z1 - z0;
                let iz = 0.5 * (z1 * z1 - z0 * z0);
                let izz = (z1.powi(3) - z0.powi(3)) / 3.0;
                m[0] += area * l;
                m[1] += area * x * l;
                m[2] += area * y * l;
                m[3] += area * iz;
                m[4] += area * x * x * l;
                m[5] += area * y * y * l;
                m[6] += area * izz;
                m[7] += area * x * y * l;
                m[8] += area * x * iz;
                m[9] += area * y * iz;
            };
            for &(a, b) in &intervals[1..] {
                if a <= z1 {
                    z1 = z1.max(b);
                } else {
                    emit(z0, z1);
                    (z0, z1) = (a, b);
                }
            }
            emit(z0, z1);
        }
    }
    let v = m[0];
    let c = Vec3::new(m[1] / v, m[2] / v, m[3] / v);
    // Second moments about the centroid.
    let sxx = m[4] - v * c.x * c.x;
    let syy = m[5] - v * c.y * c.y;
    let szz = m[6] - v * c.z * c.z;
    let sxy = m[7] - v * c.x * c.y;
    let sxz = m[8] - v * c.x * c.z;
    let syz = m[9] - v * c.y * c.z;
    let inertia = Matrix3::new(
        syy + szz,
        -sxy,
        -sxz,
        -sxy,
        sxx + szz,
        -syz,
        -sxz,
        -syz,
        sxx + syy,
    );
    UnionMassProperties {
        volume: v,
        centroid: c,
        inertia_per_density: inertia,
    }
}

/// A template reduced to what the engine needs, at unit circumscribed radius, in its
/// principal frame (body frame), centred on its centre of mass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnitShape {
    /// Template name.
    pub name: String,
    /// Sphere centres in the body (principal) frame, relative to the centre of mass.
    pub offsets: Vec<Vec3>,
    /// Sphere radii.
    pub radii: Vec<f64>,
    /// Volume at R1 = 1.
    pub volume: f64,
    /// Principal moments per unit density at R1 = 1, ascending.
    pub principal_inertia_per_density: Vec3,
    /// Rotation taking body-frame vectors to the template's frame.
    pub body_to_template: UnitQuaternion<f64>,
    /// Distance from the centre of mass to the farthest sphere surface (R1 = 1 units).
    pub bounding_radius: f64,
}

/// Columns per side used to integrate templates.
pub const TEMPLATE_COLUMNS: usize = 1024;

impl ClumpTemplate {
    /// Checks the data and reduces it to a [`UnitShape`].
    pub fn unit_shape(&self) -> DemResult<UnitShape> {
        if self.spheres.is_empty() {
            return Err(DemError::InvalidModel(format!(
                "shape `{}` has no spheres",
                self.name
            )));
        }
        for (i, s) in self.spheres.iter().enumerate() {
            require_positive(
                format!("shape[{}].spheres[{i}].radius", self.name),
                s.radius,
            )?;
            for (a, c) in ["x", "y", "z"].iter().zip(s.center) {
                require_finite(format!("shape[{}].spheres[{i}].center.{a}", self.name), c)?;
            }
        }
        let base = Vec3::from(self.spheres[0].center);
        let r1 = self
            .spheres
            .iter()
            .map(|s| (Vec3::from(s.center) - base).norm() + s.radius)
            .fold(0.0, f64::max);
        let spheres: Vec<(Vec3, f64)> = self
            .spheres
            .iter()
            .map(|s| ((Vec3::from(s.center) - base) / r1, s.radius / r1))
            .collect();
        Ok(shape_from_spheres(&self.name, &spheres, TEMPLATE_COLUMNS))
    }
}

/// Mass properties and principal frame of an arbitrary union of spheres (used for templates
/// and for big rigid bodies such as the lander disc).
pub fn shape_from_spheres(name: &str, spheres: &[(Vec3, f64)], columns: usize) -> UnitShape {
    let mp = union_mass_properties(spheres, columns);
    let eig = SymmetricEigen::new(mp.inertia_per_density);
    // Sort eigenpairs ascending and make a right-handed frame.
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut axes = Matrix3::zeros();
    for (k, &i) in idx.iter().enumerate() {
        axes.set_column(k, &eig.eigenvectors.column(i));
    }
    if axes.determinant() < 0.0 {
        let c = -axes.column(2);
        axes.set_column(2, &c);
    }
    let rot = Rotation3::from_matrix_unchecked(axes);
    let q = UnitQuaternion::from_rotation_matrix(&rot);
    let principal = Vec3::new(
        eig.eigenvalues[idx[0]],
        eig.eigenvalues[idx[1]],
        eig.eigenvalues[idx[2]],
    );
    let offsets: Vec<Vec3> = spheres
        .iter()
        .map(|(c, _)| q.inverse_transform_vector(&(c - mp.centroid)))
        .collect();
    let radii: Vec<f64> = spheres.iter().map(|s| s.1).collect();
    let bounding_radius = offsets
        .iter()
        .zip(&radii)
        .map(|(o, r)| o.norm() + r)
        .fold(0.0, f64::max);
    UnitShape {
        name: name.to_string(),
        offsets,
        radii,
        volume: mp.volume,
        principal_inertia_per_density: principal,
        body_to_template: q,
        bounding_radius,
    }
}

/// A clump shape at a given size and density: what a body is built from.
#[derive(Clone, Debug)]
pub struct ScaledClump {
    /// Sphere centres, body frame, relative to the centre of mass, m.
    pub offsets: Vec<Vec3>,
    /// Sphere radii, m.
    pub radii: Vec<f64>,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Principal moments of inertia, kg·m².
    pub principal_inertia_kg_m2: Vec3,
    /// Body → template frame rotation.
    pub body_to_template: UnitQuaternion<f64>,
    /// Distance from the centre of mass to the farthest sphere surface, m.
    pub bounding_radius_m: f64,
}

impl UnitShape {
    /// Scales to circumscribed radius `r1_m` and density `density`.
    pub fn scaled(&self, r1_m: f64, density_kg_per_m3: f64) -> ScaledClump {
        ScaledClump {
            offsets: self.offsets.iter().map(|o| o * r1_m).collect(),
            radii: self.radii.iter().map(|r| r * r1_m).collect(),
            mass_kg: self.volume * r1_m.powi(3) * density_kg_per_m3,
            principal_inertia_kg_m2: self.principal_inertia_per_density
                * (r1_m.powi(5) * density_kg_per_m3),
            body_to_template: self.body_to_template,
            bounding_radius_m: self.bounding_radius * r1_m,
        }
    }
}

impl ScaledClump {
    /// A single sphere of radius `r` and density `rho`.
    pub fn sphere(radius_m: f64, density_kg_per_m3: f64) -> Self {
        let m = density_kg_per_m3 * 4.0 / 3.0 * std::f64::consts::PI * radius_m.powi(3);
        ScaledClump {
            offsets: vec![Vec3::zeros()],
            radii: vec![radius_m],
            mass_kg: m,
            principal_inertia_kg_m2: Vec3::repeat(0.4 * m * radius_m * radius_m),
            body_to_template: UnitQuaternion::identity(),
            bounding_radius_m: radius_m,
        }
    }

    /// A rigid body made of arbitrary spheres (world-frame centres in metres), with mass
    /// properties of their union at the given density. Returns the clump and the world
    /// position of its centre of mass.
    pub fn from_spheres(spheres: &[(Vec3, f64)], density_kg_per_m3: f64) -> (Self, Vec3) {
        let mp = union_mass_properties(spheres, TEMPLATE_COLUMNS);
        let shape = shape_from_spheres("body", spheres, TEMPLATE_COLUMNS);
        (
            ScaledClump {
                offsets: shape.offsets,
                radii: shape.radii,
                mass_kg: shape.volume * density_kg_per_m3,
                principal_inertia_kg_m2: shape.principal_inertia_per_density * density_kg_per_m3,
                body_to_template: shape.body_to_template,
                bounding_radius_m: shape.bounding_radius,
            },
            mp.centroid,
        )
    }

    /// True for a one-sphere clump centred on its centre of mass.
    pub fn is_single_sphere(&self) -> bool {
        self.radii.len() == 1 && self.offsets[0] == Vec3::zeros()
    }
}
