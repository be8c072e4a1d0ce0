//! Quasi-steady, one-way-coupled analytic gas field of one or more rocket engines over the flat
//! surface `z = 0` (SI units throughout).
//!
//! # Model (sources and derivations in `docs/plume.md`)
//!
//! - **Free plume**: a point source at the centre of the nozzle exit with the Roberts /
//!   Hill–Draper angular law (L. Roberts, IAS paper 63-50, 1963, and AGARDograph 87, 1966;
//!   F. P. Hill & J. S. Draper, J. Spacecraft and Rockets 3(10), 1966): momentum flux
//!   `rho u^2 (R, theta) = (k + 2) F cos^k(theta) / (2 pi R^2)` for `theta < 90 deg`, zero behind
//!   the exit plane, with `k = gamma (gamma - 1) Me^2`. The flux integrates to `F` over a sphere
//!   about the source.
//! - **State along a ray** (derived here): steady isentropic expansion of a calorically perfect
//!   gas of frozen composition from the stagnation state `(rho_0, T0)`. With `tau = T / T0`,
//!   `u^2 = u_lim^2 (1 - tau)` and `rho = rho_0 tau^(1/(gamma-1))`, so the momentum flux fixes
//!   `tau` through `tau^(1/(gamma-1)) (1 - tau) = rho u^2 / (rho_0 u_lim^2)` (supersonic root).
//!   Far from the exit `tau -> 0` and the speed tends to the limiting speed
//!   `u_lim = sqrt(2 gamma R_gas T0 / (gamma - 1))`; the velocity is along the ray from the exit
//!   centre. The stagnation density `rho_0` follows from the exit state (below).
//! - **Exit state** (derived here, ideal thrust into vacuum): `F = (rho_e u_e^2 + p_e) A_e =
//!   p_e A_e (1 + gamma Me^2)` gives the exit static pressure `p_e`; `T_e = T0 / (1 + (gamma-1)/2
//!   Me^2)`; the pitot (Rayleigh normal-shock) pressure of the exit flow bounds the stagnation
//!   pressure the plume can produce.
//! - **Near the exit** the point source is singular. The momentum flux is held at its value at the
//!   distance `R*` where the axial flux `(k + 2) F / (2 pi R*^2)` equals the pitot pressure of the
//!   exit flow: inside the sphere of radius `R*` about the exit the free-plume state is that at
//!   `R*` on the same ray.
//! - **Surface loading**: the wall pressure is the plume's momentum flux normal to the plane,
//!   `p_w = rho u^2 cos^2(phi)` with `phi` the angle between the ray and the downward normal. For a
//!   vertical engine at height `h` this is `p_w(r) = p0(h) cos^(k+4)(theta)`, `theta = atan(r/h)`,
//!   `p0(h) = (k + 2) F / (2 pi h^2)`, and it integrates exactly to `F` over the plane. For a tilted
//!   axis (tilt `alpha`) it integrates to `F cos(alpha)` to within the share of the plume that
//!   misses the plane (about 1e-4 at 20 degrees). When the exit is closer to the plane than `R*`
//!   along its axis, the source is moved back along the axis to that distance (a virtual origin):
//!   the centreline stagnation pressure is then the pitot cap, and the load still integrates to
//!   the thrust's normal component. The stagnation pressure `p0` is the peak of `p_w`; for a tilted
//!   axis the stagnation point lies between the axis's and the vertical's foot points (closed form
//!   in [`EngineModel::stagnation_point_m`]).
//! - **Wall jet** (engineering estimate, not a solution of the flow): the gas expands
//!   isentropically from `(p0, T0)` to the local wall pressure, giving the edge speed
//!   `u_e = sqrt(2 cp T0 [1 - (p_w/p0)^((gamma-1)/gamma)])`, and the shear is the turbulent
//!   flat-plate value `tau_w = 0.0296 rho_e u_e^2 Re_x^(-1/5)`, `Re_x = rho_e u_e x / mu_e`, with
//!   `x` the distance along the surface from the stagnation point; it points away from that
//!   point. (The laminar Blasius value makes Metzger's energy flux independent of the thrust:
//!   `docs/plume.md`.)
//! - **Several engines** superpose: wall pressures and shear vectors add; in the free plume the
//!   densities and mass fluxes add (the velocity is the mass-weighted mean) and the temperature
//!   follows from the mixture's total enthalpy. This neglects the shocks and the fountain where
//!   the plumes or their wall jets meet.
//!
//! The free plume ignores the surface (no shock layer, no wall jet), the ambient (vacuum), the
//! nozzle lip and boundary layer, and any chemistry; it is meant at distances of a few exit radii
//! and more from the nozzle.

use std::f64::consts::PI;

use thiserror::Error;

use crate::dem::Vec3;

/// Molar gas constant, J/(mol K) (CODATA 2018, exact).
pub const UNIVERSAL_GAS_CONSTANT_J_PER_MOL_K: f64 = 8.314_462_618;

/// Bad input to the plume model: the field, its value and what it must satisfy. It never
/// allocates, so a per-grain query can fail cheaply.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum GasError {
    /// An engine parameter out of its range.
    #[error("engine {engine}: invalid `{field}` = {value}: {requirement}")]
    InvalidEngine {
        /// Index of the engine in the slice given to [`Plume::new`].
        engine: usize,
        /// The parameter, e.g. `thrust_n` or `axis.z`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A query point the model cannot answer for.
    #[error("invalid query `{field}` = {value}: {requirement}")]
    InvalidPoint {
        /// The coordinate, e.g. `point.z`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// [`Plume::new`] was given no engine.
    #[error("a plume needs at least one engine")]
    NoEngines,
}

/// Dynamic viscosity of the exhaust as a power law, `mu = mu_ref (T / T_ref)^omega`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLawViscosity {
    /// `mu_ref`, Pa s.
    pub reference_pa_s: f64,
    /// `T_ref`, K.
    pub reference_temperature_k: f64,
    /// `omega` (0.5 hard spheres, about 0.7 for real gases).
    pub exponent: f64,
}

impl PowerLawViscosity {
    /// The viscosity at `temperature_k` (zero at 0 K).
    #[inline]
    pub fn at(&self, temperature_k: f64) -> f64 {
        if temperature_k <= 0.0 {
            return 0.0;
        }
        self.reference_pa_s * (temperature_k / self.reference_temperature_k).powf(self.exponent)
    }
}

/// One engine, as given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Engine {
    /// Centre of the nozzle exit plane, m (above the surface: `z > 0`).
    pub position_m: Vec3,
    /// Direction of the exhaust (normalised on use): straight down, `-z`, for a level lander;
    /// tilted with the lander's attitude. Its `z` must be negative.
    pub axis: Vec3,
    /// Thrust, N (`> 0`; leave an engine that is off out of the plume).
    pub thrust_n: f64,
    /// Radius of the nozzle exit, m.
    pub exit_radius_m: f64,
    /// Mach number at the exit (`>= 1`).
    pub exit_mach: f64,
    /// Ratio of specific heats of the exhaust (`> 1`).
    pub gamma: f64,
    /// Stagnation (chamber) temperature, K.
    pub stagnation_temperature_k: f64,
    /// Mean molar mass of the exhaust, kg/mol.
    pub molar_mass_kg_per_mol: f64,
    /// Viscosity of the exhaust (for the wall shear and for drag).
    pub viscosity: PowerLawViscosity,
}

impl Engine {
    /// An engine pointing straight down with illustrative storable-propellant values: exit radius
    /// 0.75 m, exit Mach 4, gamma 1.25, T0 3000 K, 20 g/mol, viscosity 9e-5 Pa s at 3000 K with
    /// exponent 0.7. These are round numbers of the right order for a lunar descent engine, not
    /// the data of any particular one.
    pub fn illustrative(position_m: Vec3, thrust_n: f64) -> Self {
        Self {
            position_m,
            axis: -Vec3::z(),
            thrust_n,
            exit_radius_m: 0.75,
            exit_mach: 4.0,
            gamma: 1.25,
            stagnation_temperature_k: 3000.0,
            molar_mass_kg_per_mol: 0.020,
            viscosity: PowerLawViscosity {
                reference_pa_s: 9.0e-5,
                reference_temperature_k: 3000.0,
                exponent: 0.7,
            },
        }
    }
}

/// The pitot pressure behind a normal shock over the static pressure ahead of it (Rayleigh
/// pitot formula; e.g. Ames Research Staff, NACA Report 1135, 1953), for upstream Mach
/// `mach >= 1`.
pub fn rayleigh_pitot_ratio(mach: f64, gamma: f64) -> f64 {
    let m2 = mach * mach;
    let a = (gamma + 1.0).powi(2) * m2 / (4.0 * gamma * m2 - 2.0 * (gamma - 1.0));
    a.powf(gamma / (gamma - 1.0)) * (1.0 - gamma + 2.0 * gamma * m2) / (gamma + 1.0)
}

/// One engine, validated, with everything that does not depend on the query point precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineModel {
    engine: Engine,
    axis: Vec3,
    k: f64,
    gas_constant: f64,
    cp: f64,
    u_lim: f64,
    rho0: f64,
    exit_pressure: f64,
    pitot_cap: f64,
    cap_distance: f64,
    flux_coeff: f64,
    /// Virtual source for the surface loading.
    surface_source: Vec3,
    stagnation_pressure: f64,
    stagnation_point: Vec3,
    /// `max tau^(1/(gamma-1)) (1 - tau)` over the supersonic branch.
    g_max: f64,
}

fn check(
    engine: usize,
    field: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), GasError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(GasError::InvalidEngine {
            engine,
            field,
            value,
            requirement,
        })
    }
}

impl EngineModel {
    /// Validates `engine` (reported as engine `index`) and precomputes its constants.
    pub fn new(index: usize, engine: &Engine) -> Result<Self, GasError> {
        let e = engine;
        let i = index;
        for (field, value) in [
            ("position_m.x", e.position_m.x),
            ("position_m.y", e.position_m.y),
            ("axis.x", e.axis.x),
            ("axis.y", e.axis.y),
            ("axis.z", e.axis.z),
        ] {
            check(i, field, value, true, "must be finite")?;
        }
        check(
            i,
            "position_m.z",
            e.position_m.z,
            e.position_m.z > 0.0,
            "the exit must be above the surface z = 0",
        )?;
        let norm = e.axis.norm();
        check(i, "axis", norm, norm > 0.0, "must be a non-zero vector")?;
        let axis = e.axis / norm;
        check(
            i,
            "axis.z",
            axis.z,
            axis.z < 0.0,
            "the engine must point down, toward the surface",
        )?;
        check(
            i,
            "thrust_n",
            e.thrust_n,
            e.thrust_n > 0.0,
            "must be positive",
        )?;
        check(
            i,
            "exit_radius_m",
            e.exit_radius_m,
            e.exit_radius_m > 0.0,
            "must be positive",
        )?;
        check(
            i,
            "exit_mach",
            e.exit_mach,
            e.exit_mach >= 1.0,
            "must be at least 1 (a supersonic exit)",
        )?;
        check(i, "gamma", e.gamma, e.gamma > 1.0, "must be greater than 1")?;
        check(
            i,
            "stagnation_temperature_k",
            e.stagnation_temperature_k,
            e.stagnation_temperature_k > 0.0,
            "must be positive",
        )?;
        check(
            i,
            "molar_mass_kg_per_mol",
            e.molar_mass_kg_per_mol,
            e.molar_mass_kg_per_mol > 0.0,
            "must be positive",
        )?;
        let v = e.viscosity;
        check(
            i,
            "viscosity.reference_pa_s",
            v.reference_pa_s,
            v.reference_pa_s > 0.0,
            "must be positive",
        )?;
        check(
            i,
            "viscosity.reference_temperature_k",
            v.reference_temperature_k,
            v.reference_temperature_k > 0.0,
            "must be positive",
        )?;
        check(
            i,
            "viscosity.exponent",
            v.exponent,
            v.exponent >= 0.0,
            "must be non-negative",
        )?;

        let g = e.gamma;
        let me = e.exit_mach;
        let k = g * (g - 1.0) * me * me;
        let gas_constant = UNIVERSAL_GAS_CONSTANT_J_PER_MOL_K / e.molar_mass_kg_per_mol;
        let cp = g * gas_constant / (g - 1.0);
        let t0 = e.stagnation_temperature_k;
        let u_lim = (2.0 * cp * t0).sqrt();
        let expansion = 1.0 + 0.5 * (g - 1.0) * me * me;
        let exit_area = PI * e.exit_radius_m * e.exit_radius_m;
        let exit_pressure = e.thrust_n / (exit_area * (1.0 + g * me * me));
        let exit_temperature = t0 / expansion;
        let exit_density = exit_pressure / (gas_constant * exit_temperature);
        let rho0 = exit_density * expansion.powf(1.0 / (g - 1.0));
        let pitot_cap = exit_pressure * rayleigh_pitot_ratio(me, g);
        let flux_coeff = (k + 2.0) * e.thrust_n / (2.0 * PI);
        let cap_distance = (flux_coeff / pitot_cap).sqrt();

        // Surface: move the source back along the axis if the exit is within `cap_distance` of
        // the plane (measured along the axis).
        let cos_alpha = -axis.z;
        let axial_distance = e.position_m.z / cos_alpha;
        let shift = (cap_distance - axial_distance).max(0.0);
        let surface_source = e.position_m - axis * shift;
        let h = surface_source.z;
        // Peak of cos^k(theta) cos^4(phi) / h^2 on the great circle from the vertical to the axis:
        // k tan(alpha - beta) = 4 tan(beta), a quadratic in tan(beta).
        let alpha = cos_alpha.clamp(-1.0, 1.0).acos();
        let tan_alpha = alpha.tan();
        let tan_beta = 2.0 * k * tan_alpha
            / ((k + 4.0) + ((k + 4.0).powi(2) + 16.0 * k * tan_alpha * tan_alpha).sqrt());
        let beta = tan_beta.atan();
        let stagnation_pressure =
            flux_coeff * (alpha - beta).cos().powf(k) * beta.cos().powi(4) / (h * h);
        let horizontal = Vec3::new(axis.x, axis.y, 0.0);
        let hn = horizontal.norm();
        let towards = if hn > 0.0 {
            horizontal / hn
        } else {
            Vec3::zeros()
        };
        let stagnation_point =
            Vec3::new(surface_source.x, surface_source.y, 0.0) + towards * (h * tan_beta);
        let tau_peak = 1.0 / g;
        let g_max = tau_peak.powf(1.0 / (g - 1.0)) * (1.0 - tau_peak);
        Ok(Self {
            engine: *e,
            axis,
            k,
            gas_constant,
            cp,
            u_lim,
            rho0,
            exit_pressure,
            pitot_cap,
            cap_distance,
            flux_coeff,
            surface_source,
            stagnation_pressure,
            stagnation_point,
            g_max,
        })
    }

    /// The engine as given.
    pub fn engine(&self) -> &Engine {
        &self.engine
    }
    /// The unit exhaust direction.
    pub fn axis(&self) -> Vec3 {
        self.axis
    }
    /// The plume exponent `k = gamma (gamma - 1) Me^2`.
    pub fn plume_exponent(&self) -> f64 {
        self.k
    }
    /// Specific gas constant `R_universal / M`, J/(kg K).
    pub fn gas_constant_j_per_kg_k(&self) -> f64 {
        self.gas_constant
    }
    /// Limiting (maximum) speed of the expansion, `sqrt(2 cp T0)`, m/s.
    pub fn limiting_speed_m_per_s(&self) -> f64 {
        self.u_lim
    }
    /// Static pressure at the exit from the thrust, `F / (A_e (1 + gamma Me^2))`, Pa.
    pub fn exit_pressure_pa(&self) -> f64 {
        self.exit_pressure
    }
    /// Pitot (normal-shock stagnation) pressure of the exit flow: the cap on `p0`, Pa.
    pub fn pitot_cap_pa(&self) -> f64 {
        self.pitot_cap
    }
    /// `R*`: distance along the axis at which the source flow's axial momentum flux equals the
    /// pitot cap, m. Closer than this the flux is held.
    pub fn cap_distance_m(&self) -> f64 {
        self.cap_distance
    }
    /// Stagnation pressure on the surface (the peak of the wall pressure), Pa: for a vertical
    /// engine at height `h`, `min((k + 2) F / (2 pi h^2), pitot cap)`.
    pub fn stagnation_pressure_pa(&self) -> f64 {
        self.stagnation_pressure
    }
    /// Where on the surface the wall pressure peaks (`z = 0`), m.
    pub fn stagnation_point_m(&self) -> Vec3 {
        self.stagnation_point
    }

    /// Free-plume momentum flux `rho u^2` at `point` and the unit ray from the exit, or `None`
    /// behind the exit plane.
    #[inline]
    fn flux_and_ray(&self, point: &Vec3) -> Option<(f64, Vec3)> {
        let d = point - self.engine.position_m;
        let r = d.norm();
        let ray = if r > 0.0 { d / r } else { self.axis };
        let cos_theta = ray.dot(&self.axis);
        if cos_theta <= 0.0 {
            return None;
        }
        let r_eff = r.max(self.cap_distance);
        let flux = self.flux_coeff * cos_theta.powf(self.k) / (r_eff * r_eff);
        (flux > 0.0).then_some((flux, ray))
    }

    /// Free-plume momentum flux `rho u^2` at `point` (zero behind the exit plane), Pa.
    pub fn momentum_flux_pa(&self, point: &Vec3) -> f64 {
        self.flux_and_ray(point).map_or(0.0, |(f, _)| f)
    }

    /// `T / T0` on the supersonic branch for a momentum flux `flux`.
    #[inline]
    fn temperature_ratio(&self, flux: f64) -> f64 {
        let g = self.engine.gamma;
        let m = flux / (self.rho0 * self.u_lim * self.u_lim);
        if m >= self.g_max {
            return 1.0 / g;
        }
        // f(tau) = ln(tau)/(g-1) + ln(1 - tau) - ln(m) is increasing and concave on (0, 1/g);
        // Newton from tau = m^(g-1), which is left of the root, climbs to it monotonically.
        let ln_m = m.ln();
        let mut tau = m.powf(g - 1.0);
        for _ in 0..100 {
            let f = tau.ln() / (g - 1.0) + (1.0 - tau).ln() - ln_m;
            let df = 1.0 / ((g - 1.0) * tau) - 1.0 / (1.0 - tau);
            let step = f / df;
            let next = (tau - step).min(1.0 / g);
            let done = (next - tau).abs() <= 1e-15 * tau;
            tau = next;
            if done {
                break;
            }
        }
        tau
    }

    /// The free-plume gas state of this engine alone at `point` (vacuum behind the exit plane).
    pub fn gas_at(&self, point: &Vec3) -> GasState {
        let Some((flux, ray)) = self.flux_and_ray(point) else {
            return GasState::vacuum(self);
        };
        let tau = self.temperature_ratio(flux);
        let speed = self.u_lim * (1.0 - tau).sqrt();
        let density = flux / (speed * speed);
        let temperature = tau * self.engine.stagnation_temperature_k;
        GasState {
            density_kg_per_m3: density,
            velocity_m_per_s: ray * speed,
            temperature_k: temperature,
            pressure_pa: density * self.gas_constant * temperature,
            gamma: self.engine.gamma,
            gas_constant_j_per_kg_k: self.gas_constant,
            viscosity_pa_s: self.engine.viscosity.at(temperature),
        }
    }

    /// The surface loading of this engine alone at `(x, y, 0)`.
    pub fn surface_at(&self, x_m: f64, y_m: f64) -> SurfaceLoading {
        let p = Vec3::new(x_m, y_m, 0.0);
        let d = p - self.surface_source;
        let r = d.norm();
        let ray = d / r; // r >= source height > 0
        let cos_theta = ray.dot(&self.axis);
        if cos_theta <= 0.0 {
            return SurfaceLoading::ZERO;
        }
        let cos_phi = -ray.z;
        let pressure = self.flux_coeff * cos_theta.powf(self.k) * cos_phi * cos_phi / (r * r);
        if pressure <= 0.0 {
            return SurfaceLoading::ZERO;
        }
        let g = self.engine.gamma;
        let t0 = self.engine.stagnation_temperature_k;
        let ratio = (pressure / self.stagnation_pressure).min(1.0);
        let t_ratio = ratio.powf((g - 1.0) / g);
        let edge_speed = (2.0 * self.cp * t0 * (1.0 - t_ratio)).max(0.0).sqrt();
        let edge_temperature = t0 * t_ratio;
        let edge_density = pressure / (self.gas_constant * edge_temperature);
        let along = Vec3::new(
            p.x - self.stagnation_point.x,
            p.y - self.stagnation_point.y,
            0.0,
        );
        let x = along.norm();
        let (direction, shear) = if x > 0.0 && edge_speed > 0.0 {
            let mu = self.engine.viscosity.at(edge_temperature);
            // Turbulent flat plate: 0.0296 rho u^2 Re_x^(-1/5), Re_x = rho u x / mu.
            let re = edge_density * edge_speed * x / mu;
            let tau =
                TURBULENT_SKIN_FRICTION * edge_density * edge_speed * edge_speed * re.powf(-0.2);
            (along / x, tau)
        } else {
            (Vec3::zeros(), 0.0)
        };
        SurfaceLoading {
            pressure_pa: pressure,
            shear_stress_pa: direction * shear,
            edge_velocity_m_per_s: direction * edge_speed,
            edge_density_kg_per_m3: edge_density,
            edge_temperature_k: edge_temperature,
            gas_constant_j_per_kg_k: self.gas_constant,
        }
    }
}

/// Half the coefficient of Prandtl's turbulent flat-plate skin friction,
/// `c_f = 0.0592 Re_x^(-1/5)` (Schlichting, *Boundary-Layer Theory*, ch. 21, the 1/7-power law):
/// the wall shear is `0.0296 rho u^2 Re_x^(-1/5)`.
pub const TURBULENT_SKIN_FRICTION: f64 = 0.0296;

/// The gas at a point: what a drag law needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasState {
    /// kg/m^3 (zero in vacuum).
    pub density_kg_per_m3: f64,
    /// m/s.
    pub velocity_m_per_s: Vec3,
    /// Static temperature, K.
    pub temperature_k: f64,
    /// Static pressure `rho R T`, Pa.
    pub pressure_pa: f64,
    /// Ratio of specific heats.
    pub gamma: f64,
    /// Specific gas constant, J/(kg K).
    pub gas_constant_j_per_kg_k: f64,
    /// Dynamic viscosity, Pa s.
    pub viscosity_pa_s: f64,
}

impl GasState {
    fn vacuum(engine: &EngineModel) -> Self {
        Self {
            density_kg_per_m3: 0.0,
            velocity_m_per_s: Vec3::zeros(),
            temperature_k: 0.0,
            pressure_pa: 0.0,
            gamma: engine.engine.gamma,
            gas_constant_j_per_kg_k: engine.gas_constant,
            viscosity_pa_s: 0.0,
        }
    }
    /// Speed of sound `sqrt(gamma R T)`, m/s.
    pub fn speed_of_sound_m_per_s(&self) -> f64 {
        (self.gamma * self.gas_constant_j_per_kg_k * self.temperature_k).sqrt()
    }
    /// Momentum flux `rho |u|^2`, Pa.
    pub fn momentum_flux_pa(&self) -> f64 {
        self.density_kg_per_m3 * self.velocity_m_per_s.norm_squared()
    }
}

/// What the plume does to the surface at a point of `z = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceLoading {
    /// Wall pressure `p_w`, Pa.
    pub pressure_pa: f64,
    /// Wall shear stress (horizontal), Pa: turbulent boundary-layer estimate.
    pub shear_stress_pa: Vec3,
    /// Wall-jet edge velocity (horizontal), m/s: isentropic estimate (several engines:
    /// density-weighted).
    pub edge_velocity_m_per_s: Vec3,
    /// Wall-jet edge density, kg/m^3 (several engines: the sum).
    pub edge_density_kg_per_m3: f64,
    /// Wall-jet edge temperature, K (several engines: density-weighted).
    pub edge_temperature_k: f64,
    /// Specific gas constant of the wall jet, J/(kg K) (several engines: density-weighted).
    pub gas_constant_j_per_kg_k: f64,
}

impl SurfaceLoading {
    /// No load.
    pub const ZERO: Self = Self {
        pressure_pa: 0.0,
        shear_stress_pa: Vec3::new(0.0, 0.0, 0.0),
        edge_velocity_m_per_s: Vec3::new(0.0, 0.0, 0.0),
        edge_density_kg_per_m3: 0.0,
        edge_temperature_k: 0.0,
        gas_constant_j_per_kg_k: 0.0,
    };
}

/// A gas field a grain can be carried through: the free plume ([`Plume`]), the plume with its
/// wall jet near the surface ([`super::wall_jet::WallJet`]), or a uniform stream (tests).
/// `Send + Sync` and allocation-free per query, so a DEM force pass can call it per grain.
pub trait GasField: Send + Sync {
    /// The gas at `point` (finite, `z >= 0`; vacuum where there is no gas).
    fn gas(&self, point: &Vec3) -> GasState;
}

impl GasField for Plume {
    fn gas(&self, point: &Vec3) -> GasState {
        self.mixture_at(&Vec3::new(point.x, point.y, point.z.max(0.0)))
    }
}

/// A uniform stream: the same gas everywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformGas(pub GasState);

impl GasField for UniformGas {
    fn gas(&self, _point: &Vec3) -> GasState {
        self.0
    }
}

/// The engines of a lander at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Plume {
    engines: Vec<EngineModel>,
}

impl Plume {
    /// Validates the engines; the first bad field is reported with its engine's index.
    pub fn new(engines: &[Engine]) -> Result<Self, GasError> {
        if engines.is_empty() {
            return Err(GasError::NoEngines);
        }
        let engines = engines
            .iter()
            .enumerate()
            .map(|(i, e)| EngineModel::new(i, e))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { engines })
    }

    /// The validated engines.
    pub fn engines(&self) -> &[EngineModel] {
        &self.engines
    }

    /// The free-plume gas at `point` (`z >= 0`), all engines together.
    pub fn gas_at(&self, point: Vec3) -> Result<GasState, GasError> {
        for (field, value) in [
            ("point.x", point.x),
            ("point.y", point.y),
            ("point.z", point.z),
        ] {
            if !value.is_finite() {
                return Err(GasError::InvalidPoint {
                    field,
                    value,
                    requirement: "must be finite",
                });
            }
        }
        if point.z < 0.0 {
            return Err(GasError::InvalidPoint {
                field: "point.z",
                value: point.z,
                requirement: "must not be below the surface z = 0",
            });
        }
        Ok(self.mixture_at(&point))
    }

    /// The free-plume gas at `point`, unchecked (`point` finite, `z >= 0`).
    fn mixture_at(&self, point: &Vec3) -> GasState {
        let point = *point;
        if let [one] = self.engines.as_slice() {
            return one.gas_at(&point);
        }
        // Mixture: densities and mass fluxes add; total enthalpy, cp, R and mu are mass-weighted.
        let (mut rho, mut mass_flux, mut h0, mut cp, mut r_gas) =
            (0.0, Vec3::zeros(), 0.0, 0.0, 0.0);
        for e in &self.engines {
            let s = e.gas_at(&point);
            let m = s.density_kg_per_m3;
            if m <= 0.0 {
                continue;
            }
            rho += m;
            mass_flux += s.velocity_m_per_s * m;
            h0 += m * e.cp * e.engine.stagnation_temperature_k;
            cp += m * e.cp;
            r_gas += m * e.gas_constant;
        }
        if rho <= 0.0 {
            return GasState::vacuum(&self.engines[0]);
        }
        let velocity = mass_flux / rho;
        let (h0, cp, r_gas) = (h0 / rho, cp / rho, r_gas / rho);
        let temperature = ((h0 - 0.5 * velocity.norm_squared()) / cp).max(0.0);
        let mut mu = 0.0;
        for e in &self.engines {
            let m = e.gas_at(&point).density_kg_per_m3;
            mu += m * e.engine.viscosity.at(temperature);
        }
        GasState {
            density_kg_per_m3: rho,
            velocity_m_per_s: velocity,
            temperature_k: temperature,
            pressure_pa: rho * r_gas * temperature,
            gamma: cp / (cp - r_gas),
            gas_constant_j_per_kg_k: r_gas,
            viscosity_pa_s: mu / rho,
        }
    }

    /// The surface loading at `(x, y, 0)`, all engines together: pressures and shear stresses
    /// add; the edge density adds and the edge velocity is the density-weighted mean.
    pub fn surface_at(&self, x_m: f64, y_m: f64) -> Result<SurfaceLoading, GasError> {
        for (field, value) in [("x_m", x_m), ("y_m", y_m)] {
            if !value.is_finite() {
                return Err(GasError::InvalidPoint {
                    field,
                    value,
                    requirement: "must be finite",
                });
            }
        }
        let mut total = SurfaceLoading::ZERO;
        let (mut momentum, mut heat, mut r_gas) = (Vec3::zeros(), 0.0, 0.0);
        for e in &self.engines {
            let s = e.surface_at(x_m, y_m);
            total.pressure_pa += s.pressure_pa;
            total.shear_stress_pa += s.shear_stress_pa;
            total.edge_density_kg_per_m3 += s.edge_density_kg_per_m3;
            momentum += s.edge_velocity_m_per_s * s.edge_density_kg_per_m3;
            heat += s.edge_temperature_k * s.edge_density_kg_per_m3;
            r_gas += s.gas_constant_j_per_kg_k * s.edge_density_kg_per_m3;
        }
        let rho = total.edge_density_kg_per_m3;
        if rho > 0.0 {
            total.edge_velocity_m_per_s = momentum / rho;
            total.edge_temperature_k = heat / rho;
            total.gas_constant_j_per_kg_k = r_gas / rho;
        }
        Ok(total)
    }
}
