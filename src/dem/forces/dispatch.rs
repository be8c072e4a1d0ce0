//! Processor dispatch: which compiled variant of the contact law runs. The law of
//! [`super::law`] is compiled three times, through `#[target_feature]` entry points: for
//! AVX-512 (F and VL) with 4 lanes, for AVX2 with 8 (both with the AVX2 gather and rows of
//! [`super::gather`]) and portably with 2. [`kernel`] picks the best the processor has, once;
//! [`law_variant`] names it for reports. The results are the same bit for bit whichever runs.

#[cfg(target_arch = "x86_64")]
use super::gather::{
    Gathered, GroupRefs, KinLanes, Results, Rows, avx2_gather, avx2_rows, avx2_side, transpose4,
};
use super::gather::{column_gather, column_rows, column_side};
use super::law::{touching_pairs_lanes, wall_contacts_lanes};
use super::sums::{CrossEntry, SphereSum};
use super::{ForceInput, WallTouch};
use crate::dem::Vec3;
use crate::dem::body::SphereKin;
#[cfg(target_arch = "x86_64")]
use crate::dem::lanes::{Lanes, V3};
use crate::dem::neighbor::WallSlot;

/// [`wall_contacts_lanes`] compiled for an instruction set with `$n` lanes, rows gathered and
/// results transposed with AVX2 (as phase 2; the same lane counts as phase 2's variants).
macro_rules! walls_with_feature {
    ($name:ident, $feat:literal, $n:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        unsafe fn $name(
            t: &[WallTouch],
            s: &mut [WallSlot],
            lo: usize,
            bs: &mut [SphereSum],
            inp: &ForceInput,
        ) {
            let side = |records: &[&SphereKin; $n]| avx2_side!($n, records);
            wall_contacts_lanes::<$n>(t, s, lo, bs, inp, side, avx2_rows!($n))
        }
    };
}
walls_with_feature!(wall_contacts_avx512, "avx512f,avx512vl", 4);
walls_with_feature!(wall_contacts_avx2, "avx2", 8);

/// [`wall_contacts_lanes`] compiled for `kernel` (as [`touching_pairs_on`]); the results are
/// the same whichever runs.
///
/// # Safety
/// The processor must support `kernel`'s instruction set.
pub(super) unsafe fn wall_contacts_on(
    kernel: Kernel,
    touch: &[WallTouch],
    slots: &mut [WallSlot],
    lo: usize,
    bs: &mut [SphereSum],
    inp: &ForceInput,
) {
    match kernel {
        // SAFETY: the caller's promise: the processor supports AVX-512F and AVX-512VL.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { wall_contacts_avx512(touch, slots, lo, bs, inp) },
        // SAFETY: the caller's promise: the processor supports AVX2.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { wall_contacts_avx2(touch, slots, lo, bs, inp) },
        Kernel::Portable => wall_contacts_portable(touch, slots, lo, bs, inp),
    }
}

/// [`wall_contacts_lanes`] on any processor: two lanes, column by column.
fn wall_contacts_portable(
    touch: &[WallTouch],
    slots: &mut [WallSlot],
    lo: usize,
    bs: &mut [SphereSum],
    inp: &ForceInput,
) {
    let side = |records: &[&SphereKin; 2]| column_side(records);
    wall_contacts_lanes::<2>(touch, slots, lo, bs, inp, side, column_rows)
}

macro_rules! lanes_with_feature {
    ($name:ident, $feat:literal, $n:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feat)]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $name(
            touching: &[u32],
            owner: &[u32],
            partner: &[u32],
            xis: &mut [Vec3],
            ps: usize,
            block: (usize, usize),
            bs: &mut [SphereSum],
            cross: &mut Vec<CrossEntry>,
            inp: &ForceInput,
        ) {
            let (gather, rows) = (avx2_gather!($n), avx2_rows!($n));
            touching_pairs_lanes::<$n>(
                touching, owner, partner, xis, ps, block, bs, cross, inp, gather, rows,
            )
        }
    };
}
lanes_with_feature!(touching_pairs_avx512, "avx512f,avx512vl", 4);
lanes_with_feature!(touching_pairs_avx2, "avx2", 8);

/// Phase 2 compiled for `kernel` ([`kernel`] picks the best variant the processor has): with
/// AVX-512 4 lanes, one 256-bit register per value, drawn from AVX-512VL's 32 registers
/// instead of AVX2's 16, so the law spills less; with AVX2 8 lanes (two registers per value:
/// two groups' chains of square roots and divisions overlap), else 2. The results are the
/// same whichever runs: the lane arithmetic is identical.
///
/// # Safety
/// The processor must support `kernel`'s instruction set.
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn touching_pairs_on(
    kernel: Kernel,
    touching: &[u32],
    owner: &[u32],
    partner: &[u32],
    xis: &mut [Vec3],
    ps: usize,
    block: (usize, usize),
    bs: &mut [SphereSum],
    cross: &mut Vec<CrossEntry>,
    inp: &ForceInput,
) {
    match kernel {
        // SAFETY: the caller's promise: the processor supports AVX-512F and AVX-512VL.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe {
            touching_pairs_avx512(touching, owner, partner, xis, ps, block, bs, cross, inp)
        },
        // SAFETY: the caller's promise: the processor supports AVX2.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe {
            touching_pairs_avx2(touching, owner, partner, xis, ps, block, bs, cross, inp)
        },
        Kernel::Portable => touching_pairs_lanes::<2>(
            touching,
            owner,
            partner,
            xis,
            ps,
            block,
            bs,
            cross,
            inp,
            column_gather,
            column_rows,
        ),
    }
}

/// Which compiled variant of the contact law runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kernel {
    /// AVX-512F and AVX-512VL, 4 lanes.
    #[cfg(target_arch = "x86_64")]
    Avx512,
    /// AVX2, 8 lanes.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// Any processor, 2 lanes.
    Portable,
}

/// The variant to run on this processor, chosen once (it is asked for every run of pairs, and
/// reading the environment takes a lock): AVX-512 (F and VL) where present, else AVX2, else
/// portable. `LUNAR_DUST_NO_AVX512` set in the environment skips the AVX-512 one, to compare
/// the two on one machine; the results are the same bit for bit.
pub(super) fn kernel() -> Kernel {
    static CHOICE: std::sync::OnceLock<Kernel> = std::sync::OnceLock::new();
    *CHOICE.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if has_avx512_variant() && std::env::var_os("LUNAR_DUST_NO_AVX512").is_none() {
                return Kernel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Kernel::Avx2;
            }
        }
        Kernel::Portable
    })
}

/// Whether the processor runs the AVX-512 variant (it is compiled for AVX-512F and VL).
#[cfg(target_arch = "x86_64")]
pub(super) fn has_avx512_variant() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
}

/// The variant of the contact law that runs on this processor, for reports: instruction set
/// and lanes per group (`avx512vl-4`, `avx2-8` or `portable-2`). The results are the same
/// whichever runs; the speed is not.
pub fn law_variant() -> &'static str {
    match kernel() {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => "avx512vl-4",
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => "avx2-8",
        Kernel::Portable => "portable-2",
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::scan::separation;
    use super::super::test_support::{awake_input, bits, material, sum_bits, vector_kernels};
    use super::*;
    use crate::dem::contact::NormalDashpot;
    use crate::dem::material::{Material, MaterialId, MaterialTable};
    use crate::dem::wall::Wall;

    /// The variant chosen is the best the processor has: AVX-512 where it has AVX-512F and VL
    /// (unless `LUNAR_DUST_NO_AVX512` is set), else AVX2, else portable; and reports name it.
    #[test]
    fn law_variant_is_the_best_the_processor_has() {
        #[allow(unused_mut)]
        let mut expected = "portable-2";
        #[cfg(target_arch = "x86_64")]
        {
            let avx512 = std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::env::var_os("LUNAR_DUST_NO_AVX512").is_none();
            if avx512 {
                expected = "avx512vl-4";
            } else if std::arch::is_x86_feature_detected!("avx2") {
                expected = "avx2-8";
            }
        }
        assert_eq!(law_variant(), expected);
    }

    /// Phase 2 in every vector variant the processor has (AVX2, AVX-512: rows gathered and
    /// results transposed) against the portable variant (two lanes, column by column): the same
    /// bits for every sum, history and cross share, on random touching pairs with partners inside
    /// and outside the block, groups of every length, one material and two.
    #[test]
    fn vector_phase_two_matches_portable() {
        let kernels = vector_kernels();
        if kernels.is_empty() {
            eprintln!("no AVX2 here: only the portable phase 2 exists to test");
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // A jittered 4 x 4 x 3 lattice of spheres that overlap their neighbours.
        let mut kin = Vec::new();
        for i in 0..48 {
            let (x, y, z) = ((i % 4) as f64, ((i / 4) % 4) as f64, (i / 16) as f64);
            let mut v = || Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            let pos = Vec3::new(x, y, z) * 1.9e-3 + v() * 2e-4;
            kin.push(SphereKin {
                pos,
                radius: 1e-3 + 1e-4 * v().x,
                vel: v() * 0.3,
                omega: v() * 40.0,
                inv_mass: if i % 11 == 5 {
                    0.0
                } else {
                    1e5 * (1.0 + v().y)
                },
            });
        }
        let (mut owner, mut partner) = (Vec::new(), Vec::new());
        for i in 0..kin.len() {
            for j in i + 1..kin.len() {
                let (d2, r) = separation(&kin[i], &kin[j]);
                if d2 < r * r && i < 30 {
                    owner.push(i as u32);
                    partner.push(j as u32);
                }
            }
        }
        assert!(owner.len() > 60, "{} pairs", owner.len());
        let xis0: Vec<Vec3> = (0..owner.len())
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 1e-5)
            .collect();
        for materials_used in [1, 2] {
            let mut materials = MaterialTable::default();
            materials.add(material("a", 1e5, 0.3)).unwrap();
            if materials_used == 2 {
                materials.add(material("b", 4e5, 0.5)).unwrap();
            }
            let ids: Vec<MaterialId> = (0..kin.len())
                .map(|i| (i % materials_used) as MaterialId)
                .collect();
            for law in [NormalDashpot::NoTension, NormalDashpot::Tensile] {
                let inp = awake_input(&kin, &ids, &materials, &[], law);
                for len in [1, 3, 8, 9, 17, owner.len()] {
                    let touching: Vec<u32> = (0..len as u32).collect();
                    let run = |kernel: Kernel| {
                        let (mut xis, mut cross) = (xis0.clone(), Vec::new());
                        let mut sums = vec![SphereSum::default(); 30];
                        let args = (&touching[..], &owner[..], &partner[..]);
                        // SAFETY: `vector_kernels` lists only what the processor supports.
                        unsafe {
                            touching_pairs_on(
                                kernel,
                                args.0,
                                args.1,
                                args.2,
                                &mut xis,
                                0,
                                (0, 30),
                                &mut sums,
                                &mut cross,
                                &inp,
                            )
                        };
                        let sums = sum_bits(&sums);
                        let cross: Vec<_> = cross
                            .iter()
                            .map(|e| (e.sphere, bits(&e.force), bits(&e.torque)))
                            .collect();
                        (sums, xis.iter().map(bits).collect::<Vec<_>>(), cross)
                    };
                    let portable = run(Kernel::Portable);
                    if len == owner.len() {
                        assert!(!portable.2.is_empty(), "no cross shares tested");
                    }
                    for &kernel in &kernels {
                        assert_eq!(
                            run(kernel),
                            portable,
                            "{kernel:?}, {materials_used} material(s), {law:?}, {len} pairs"
                        );
                    }
                }
            }
        }
    }

    /// The wall law in every vector variant the processor has (AVX2, AVX-512: rows gathered,
    /// results transposed) against the portable variant: the same bits for every slot's force and
    /// history and every sum, on spheres touching a still floor, a moving side wall and a box,
    /// with group lengths 1 to all, one material and two (the side wall of the second).
    #[test]
    fn vector_walls_match_portable() {
        let kernels = vector_kernels();
        if kernels.is_empty() {
            eprintln!("no AVX2 here: only the portable wall law exists to test");
            return;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut materials = MaterialTable::default();
        for (name, kn, mu) in [("a", 1e5, 0.3), ("b", 3e5, 0.5)] {
            materials
                .add(Material {
                    name: name.into(),
                    density_kg_per_m3: 2770.0,
                    normal_stiffness_n_per_m: kn,
                    tangential_stiffness_n_per_m: 0.7 * kn,
                    friction_coefficient: mu,
                    normal_damping_ratio: 0.7,
                    tangential_damping_ratio: 0.4,
                    rolling_friction_coefficient: 0.0,
                    rolling_damping_ratio: 0.0,
                })
                .unwrap();
        }
        let mut side = Wall::plane("side", Vec3::new(0.0, 0.0, 0.0), Vec3::x(), 1);
        side.velocity_mps = Vec3::new(0.02, -0.01, 0.005);
        let still = [
            Wall::plane("floor", Vec3::zeros(), Vec3::z(), 0),
            Wall::cuboid("box", Vec3::new(5e-3, 5e-3, 3e-3), Vec3::repeat(1e-3), 0),
        ];
        let mut kin = Vec::new();
        let mut slots = Vec::new();
        for i in 0..40 {
            let mut v = || Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            let pos =
                Vec3::new(0.9e-3, 0.9e-3, 0.9e-3) + v().component_mul(&Vec3::new(2e-4, 1e-2, 2e-4));
            kin.push(SphereKin {
                pos: if i % 5 == 4 {
                    Vec3::new(5e-3, 5e-3, 4.9e-3) + v() * 2e-4
                } else {
                    pos
                },
                radius: 1e-3 + 1e-4 * v().x,
                vel: v() * 0.3,
                omega: v() * 40.0,
                inv_mass: 1e5 * (1.0 + v().y),
            });
            for wall in 0..3 {
                slots.push(WallSlot {
                    sphere: i,
                    wall,
                    xi: v() * 1e-5,
                    roll: Vec3::zeros(),
                    force: Vec3::zeros(),
                });
            }
        }
        for walls in [
            vec![still[0].clone(), side.clone(), still[1].clone()],
            still.to_vec(),
        ] {
            for used in [1usize, 2] {
                let ids: Vec<MaterialId> =
                    (0..kin.len()).map(|i| (i % used) as MaterialId).collect();
                let mut table = MaterialTable::default();
                for m in 0..used {
                    table.add(materials.get(m as MaterialId).clone()).unwrap();
                }
                let walls: Vec<Wall> = walls
                    .iter()
                    .map(|w| Wall {
                        material: w.material.min(used as MaterialId - 1),
                        ..w.clone()
                    })
                    .collect();
                let inp = awake_input(&kin, &ids, &table, &walls, NormalDashpot::NoTension);
                let touch: Vec<WallTouch> = slots
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| (s.wall as usize) < walls.len())
                    .filter_map(|(k, s)| {
                        let a = &kin[s.sphere as usize];
                        let (dist, normal) = walls[s.wall as usize].distance(&a.pos);
                        (dist < a.radius).then_some(WallTouch {
                            slot: k as u32,
                            normal,
                            overlap_m: a.radius - dist,
                        })
                    })
                    .collect();
                assert!(touch.len() > 30, "{} wall contacts", touch.len());
                for len in [1, 5, 8, 13, touch.len()] {
                    let run = |kernel: Kernel| {
                        let mut slots = slots.clone();
                        let mut sums = vec![SphereSum::default(); kin.len()];
                        // SAFETY: `vector_kernels` lists only what the processor supports.
                        unsafe {
                            wall_contacts_on(kernel, &touch[..len], &mut slots, 0, &mut sums, &inp)
                        };
                        let sums = sum_bits(&sums);
                        let slots: Vec<_> = slots
                            .iter()
                            .map(|s| (bits(&s.xi), bits(&s.force)))
                            .collect();
                        (sums, slots)
                    };
                    let portable = run(Kernel::Portable);
                    for &kernel in &kernels {
                        assert_eq!(
                            run(kernel),
                            portable,
                            "{kernel:?}, {used} material(s), {} walls, {len} contacts",
                            walls.len()
                        );
                    }
                }
            }
        }
    }
}
