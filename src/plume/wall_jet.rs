//! The gas near the surface: the wall jet the impinging plume turns into, under the free plume.
//!
//! # Model (derived here; `docs/plume.md`, "The wall jet's profile")
//!
//! On a polar grid about the stagnation point each sector is a radial wall jet, fed by the mass
//! flux the free plume brings onto the surface inside the radius. At radius `r`:
//!
//! - **Edge state**: the isentropic edge speed `u_e`, density `rho_e` and temperature `T_e` of
//!   [`super::gas::SurfaceLoading`].
//! - **Boundary layer**: turbulent, with Prandtl's 1/7-power profile
//!   `u = u_e (z / delta)^(1/7)` and thickness `delta = 0.37 x Re_x^(-1/5)`,
//!   `Re_x = rho_e u_e x / mu_e` (Schlichting, *Boundary-Layer Theory*, ch. 21: the same law
//!   as the wall shear), `x = r` the distance from the stagnation point.
//! - **Jet thickness** from mass conservation: the jet carries all the mass that fell inside
//!   `r`, `mdot(r) = dphi r rho_e u_e (Z - delta / 8)`, so its thickness is
//!   `Z = mdot / (dphi r rho_e u_e) + delta / 8`; above the boundary layer it moves at `u_e`
//!   (an inviscid core). Where the layer would be thicker than the jet, the jet is all boundary
//!   layer, `Z = delta = 8 mdot / (7 dphi r rho_e u_e)`.
//! - **Vertical velocity** from continuity: the mass below a streamline is constant along it,
//!   `m(r, z) = r rho_e u_e f(z)` with `f(z) = integral_0^z u / u_e`, so a streamline's slope
//!   is `dz/dr = -(dm/dr) / (dm/dz)`, and the gas flows along it at the profile's speed `u`
//!   (turned, not sped up: no gas outruns the limiting speed). Where the jet thickens
//!   downstream its gas rises; near the stagnation point, where the jet is fed from above, it
//!   sinks. Beyond about one altitude from the stagnation point the wall pressure that
//!   confines the jet falls steeply and the jet lifts off the surface: its streamlines turn up
//!   steeply where the gas is already thin.
//! - Above the jet, and outside the grid, the gas is the free plume ([`Plume`]).
//!
//! The jet's gas has the edge density and temperature through its whole thickness (the
//! boundary layer's heating by friction is not modelled), the gas constant, ratio of specific
//! heats and viscosity law of the first engine, and flows away from the stagnation point.

use std::f64::consts::PI;

use super::gas::{GasField, GasState, Plume};
use super::steady::{SteadyError, SurfaceGrid};
use crate::dem::Vec3;

/// Schlichting's thickness coefficient of the turbulent 1/7-power boundary layer on a flat
/// plate, `delta = 0.37 x Re_x^(-1/5)` (*Boundary-Layer Theory*, ch. 21; it goes with the skin
/// friction [`super::gas::TURBULENT_SKIN_FRICTION`]).
pub const TURBULENT_THICKNESS: f64 = 0.37;

/// One grid point of the jet (a ring's mid-radius in one sector).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Station {
    /// `r rho_e u_e`, kg/(m s).
    carried: f64,
    /// Boundary-layer thickness, m.
    layer_m: f64,
    /// Jet thickness, m (zero: no jet here).
    jet_m: f64,
    edge_speed_m_per_s: f64,
    edge_density_kg_per_m3: f64,
    edge_temperature_k: f64,
}

impl Station {
    /// `f(z) = integral_0^z u / u_e dz'`, m.
    #[inline]
    fn profile_integral(&self, z: f64) -> f64 {
        let z = z.min(self.jet_m);
        if z <= self.layer_m {
            0.875 * self.layer_m * (z / self.layer_m).powf(8.0 / 7.0)
        } else {
            0.875 * self.layer_m + (z - self.layer_m)
        }
    }
    /// `u / u_e` at `z`.
    #[inline]
    fn profile(&self, z: f64) -> f64 {
        if z < self.layer_m {
            (z / self.layer_m).powf(1.0 / 7.0)
        } else {
            1.0
        }
    }
}

/// The free plume with its wall jet near the surface (a [`GasField`]).
#[derive(Debug, Clone)]
pub struct WallJet {
    plume: Plume,
    centre_m: Vec3,
    /// Ring mid-radii, m.
    radii_m: Vec<f64>,
    sectors: usize,
    /// `ring * sectors + sector`.
    stations: Vec<Station>,
    gamma: f64,
    gas_constant: f64,
}

impl WallJet {
    /// The wall jet of `plume` on `grid` (about the stagnation point).
    pub fn new(plume: &Plume, grid: &SurfaceGrid) -> Result<Self, SteadyError> {
        let gas = |e: super::gas::GasError| SteadyError::Gas(e.to_string());
        let s = grid.sectors;
        let rings = grid.rings();
        let dphi = 2.0 * PI / s as f64;
        let c = grid.centre_m;
        let first = &plume.engines()[0];
        let viscosity = first.engine().viscosity;
        // Mass flux onto the surface, kg/(m^2 s): the free plume's downward mass flux at z = 0.
        let inflow = |x: f64, y: f64| {
            let g = plume.gas(&Vec3::new(x, y, 0.0));
            (-g.density_kg_per_m3 * g.velocity_m_per_s.z).max(0.0)
        };
        let inner_area = PI * grid.edges_m[0] * grid.edges_m[0];
        let mut fed = vec![inflow(c.x, c.y) * inner_area / s as f64; s];
        let mut stations = vec![Station::default(); rings * s];
        let mut radii = Vec::with_capacity(rings);
        for i in 0..rings {
            let r = grid.radius_m(i);
            radii.push(r);
            let half_in = 0.5 * dphi * (r * r - grid.edges_m[i].powi(2));
            let half_out = 0.5 * dphi * (grid.edges_m[i + 1].powi(2) - r * r);
            for (j, fed_j) in fed.iter_mut().enumerate() {
                let phi = grid.azimuth_rad(j);
                let (x, y) = (c.x + r * phi.cos(), c.y + r * phi.sin());
                let load = plume.surface_at(x, y).map_err(gas)?;
                let q = inflow(x, y);
                *fed_j += q * half_in;
                let mdot = *fed_j;
                *fed_j += q * half_out;
                let (u_e, rho_e, t_e) = (
                    load.edge_velocity_m_per_s.norm(),
                    load.edge_density_kg_per_m3,
                    load.edge_temperature_k,
                );
                let carried = r * rho_e * u_e;
                let mu = viscosity.at(t_e);
                let mut st = Station {
                    carried,
                    edge_speed_m_per_s: u_e,
                    edge_density_kg_per_m3: rho_e,
                    edge_temperature_k: t_e,
                    ..Station::default()
                };
                if carried > 0.0 && mu > 0.0 && mdot > 0.0 {
                    let re = rho_e * u_e * r / mu;
                    let layer = TURBULENT_THICKNESS * r * re.powf(-0.2);
                    let core = mdot / (dphi * carried);
                    if core >= 0.875 * layer {
                        st.layer_m = layer;
                        st.jet_m = core + layer / 8.0;
                    } else {
                        st.layer_m = core / 0.875;
                        st.jet_m = st.layer_m;
                    }
                }
                stations[i * s + j] = st;
            }
        }
        let gas_constant = first.gas_constant_j_per_kg_k();
        Ok(Self {
            plume: plume.clone(),
            centre_m: c,
            radii_m: radii,
            sectors: s,
            stations,
            gamma: first.engine().gamma,
            gas_constant,
        })
    }

    /// The free plume above the jet.
    pub fn plume(&self) -> &Plume {
        &self.plume
    }

    /// The stagnation point the jet flows away from, m.
    pub fn centre_m(&self) -> Vec3 {
        self.centre_m
    }

    /// The outermost radius the jet is resolved to, m (beyond it: the free plume).
    pub fn outer_radius_m(&self) -> f64 {
        *self.radii_m.last().unwrap_or(&0.0)
    }

    /// The jet's thickness at `(x, y)`, m (zero where there is none).
    pub fn thickness_m(&self, x_m: f64, y_m: f64) -> f64 {
        self.locate(x_m, y_m)
            .map_or(0.0, |(a, b, w, _, _)| lerp(a.jet_m, b.jet_m, w))
    }

    /// The boundary layer's thickness at `(x, y)`, m (zero where there is no jet).
    pub fn layer_thickness_m(&self, x_m: f64, y_m: f64) -> f64 {
        self.locate(x_m, y_m)
            .map_or(0.0, |(a, b, w, _, _)| lerp(a.layer_m, b.layer_m, w))
    }

    /// The two stations about `(x, y)` along its sector, the weight of the outer one, the
    /// radial spacing, and the outward direction; None off the grid.
    #[inline]
    fn locate(&self, x: f64, y: f64) -> Option<(&Station, &Station, f64, f64, Vec3)> {
        let (dx, dy) = (x - self.centre_m.x, y - self.centre_m.y);
        let r = dx.hypot(dy);
        let n = self.radii_m.len();
        if n < 2 || r < self.radii_m[0] || r >= self.radii_m[n - 1] {
            return None;
        }
        let phi = dy.atan2(dx).rem_euclid(2.0 * PI);
        let j = ((phi / (2.0 * PI) * self.sectors as f64) as usize).min(self.sectors - 1);
        // Geometric rings: the index from the logarithm, then a guard step.
        let q = (self.radii_m[1] / self.radii_m[0]).ln();
        let mut i = (((r / self.radii_m[0]).ln() / q) as usize).min(n - 2);
        while i > 0 && self.radii_m[i] > r {
            i -= 1;
        }
        while i + 2 < n && self.radii_m[i + 1] <= r {
            i += 1;
        }
        let (r0, r1) = (self.radii_m[i], self.radii_m[i + 1]);
        let a = &self.stations[i * self.sectors + j];
        let b = &self.stations[(i + 1) * self.sectors + j];
        Some((
            a,
            b,
            (r - r0) / (r1 - r0),
            r1 - r0,
            Vec3::new(dx / r, dy / r, 0.0),
        ))
    }
}

#[inline]
fn lerp(a: f64, b: f64, w: f64) -> f64 {
    a + (b - a) * w
}

impl GasField for WallJet {
    fn gas(&self, point: &Vec3) -> GasState {
        let z = point.z.max(0.0);
        let Some((a, b, w, dr, out)) = self.locate(point.x, point.y) else {
            return self.plume.gas(point);
        };
        let jet = lerp(a.jet_m, b.jet_m, w);
        if a.jet_m <= 0.0 || b.jet_m <= 0.0 || z >= jet {
            return self.plume.gas(point);
        }
        let here = Station {
            carried: lerp(a.carried, b.carried, w),
            layer_m: lerp(a.layer_m, b.layer_m, w),
            jet_m: jet,
            edge_speed_m_per_s: lerp(a.edge_speed_m_per_s, b.edge_speed_m_per_s, w),
            edge_density_kg_per_m3: lerp(a.edge_density_kg_per_m3, b.edge_density_kg_per_m3, w),
            edge_temperature_k: lerp(a.edge_temperature_k, b.edge_temperature_k, w),
        };
        let shape = here.profile(z);
        let u = here.edge_speed_m_per_s * shape;
        // Streamline slope: -(dm/dr) / (dm/dz), m = carried * f(z).
        let dm_dr = (b.carried * b.profile_integral(z) - a.carried * a.profile_integral(z)) / dr;
        let dm_dz = here.carried * shape;
        let slope = if dm_dz > 0.0 { -dm_dr / dm_dz } else { 0.0 };
        let t = here.edge_temperature_k;
        let viscosity = self.plume.engines()[0].engine().viscosity.at(t);
        // The slope turns the flow; it does not speed it up (the speed is the profile's).
        let (sin_a, cos_a) = slope.atan().sin_cos();
        GasState {
            density_kg_per_m3: here.edge_density_kg_per_m3,
            velocity_m_per_s: (out * cos_a + Vec3::z() * sin_a) * u,
            temperature_k: t,
            pressure_pa: here.edge_density_kg_per_m3 * self.gas_constant * t,
            gamma: self.gamma,
            gas_constant_j_per_kg_k: self.gas_constant,
            viscosity_pa_s: viscosity,
        }
    }
}
