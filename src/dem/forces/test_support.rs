//! Helpers shared by the force pass's unit tests.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::ForceInput;
use super::dispatch::Kernel;
#[cfg(target_arch = "x86_64")]
use super::dispatch::has_avx512_variant;
use super::sums::SphereSum;
use crate::dem::Vec3;
use crate::dem::body::SphereKin;
use crate::dem::contact::NormalDashpot;
use crate::dem::material::{Material, MaterialId, MaterialTable};
use crate::dem::wall::Wall;

/// A force pass's input for spheres that are all awake, with a step of 2 µs and nothing
/// counted.
pub(super) fn awake_input<'a>(
    kin: &'a [SphereKin],
    material: &'a [MaterialId],
    materials: &'a MaterialTable,
    walls: &'a [Wall],
    law: NormalDashpot,
) -> ForceInput<'a> {
    ForceInput {
        kin,
        material,
        materials,
        walls,
        dt_s: 2e-6,
        law,
        asleep: &[],
        any_asleep: false,
        awake_block: &[],
        wake: None,
        contact_count: None,
    }
}

/// A material of stiffness `kn` (ks = 0.8 kn) and friction `mu`, damped in both directions.
pub(super) fn material(name: &str, kn: f64, mu: f64) -> Material {
    Material {
        name: name.into(),
        density_kg_per_m3: 2770.0,
        normal_stiffness_n_per_m: kn,
        tangential_stiffness_n_per_m: 0.8 * kn,
        friction_coefficient: mu,
        normal_damping_ratio: 0.7,
        tangential_damping_ratio: 0.3,
        rolling_friction_coefficient: 0.0,
        rolling_damping_ratio: 0.0,
    }
}

/// The bits of a vector, for comparisons that must be exact.
pub(super) fn bits(v: &Vec3) -> nalgebra::Vector3<u64> {
    v.map(f64::to_bits)
}

/// The bits of every sum's force and torque.
pub(super) fn sum_bits(
    sums: &[SphereSum],
) -> Vec<(nalgebra::Vector3<u64>, nalgebra::Vector3<u64>)> {
    sums.iter()
        .map(|s| (bits(&s.force()), bits(&s.torque())))
        .collect()
}

/// The vector variants this processor runs: each is tested against the portable one.
pub(super) fn vector_kernels() -> Vec<Kernel> {
    #[allow(unused_mut)]
    let mut kernels = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx512_variant() {
            kernels.push(Kernel::Avx512);
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            kernels.push(Kernel::Avx2);
        }
    }
    kernels
}

/// Spheres of radius 1 mm jittered along a line 1.9 mm apart, about half of them
/// touching their next neighbours, and random pairs among them.
pub(super) fn scan_case(seed: u64, pairs: usize) -> (Vec<SphereKin>, Vec<u32>, Vec<u32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let kin: Vec<SphereKin> = (0..64)
        .map(|i| SphereKin {
            pos: Vec3::new(1.9e-3 * i as f64, 3e-4 * rng.random::<f64>(), 0.0),
            radius: 1e-3 + 1e-4 * (rng.random::<f64>() - 0.5),
            ..Default::default()
        })
        .collect();
    let (mut owner, mut partner) = (Vec::new(), Vec::new());
    for _ in 0..pairs {
        let i = rng.random_range(0..63u32);
        owner.push(i);
        partner.push(i + rng.random_range(1..3u32).min(63 - i));
    }
    (kin, owner, partner)
}
