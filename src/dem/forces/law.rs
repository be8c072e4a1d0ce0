//! Phase 2 of the force pass: the contact law ([`crate::dem::contact::spring_dashpot`]) on a
//! block's touching sphere pairs and touching wall contacts, `N` contacts to a group, one per
//! lane. Written once for any width; [`super::dispatch`] compiles it for each instruction set
//! with the gather and the rows of [`super::gather`]. The lane arithmetic is the same whatever
//! the width and wherever it runs, and results are applied one contact after the other in
//! list order, so the sums are those of one contact at a time.

use super::gather::{Gathered, GroupRefs, KinLanes, Results, Rows};
use super::sums::{CrossEntry, SphereSum};
use super::{ForceInput, WallTouch};
use crate::dem::Vec3;
use crate::dem::body::SphereKin;
use crate::dem::contact::{
    LawParams, NormalDashpot, RollingParams, rolling_resistance, spring_dashpot,
    sqrt_effective_mass,
};
use crate::dem::lanes::{Lanes, Real, V3};
use crate::dem::material::{MaterialTable, PairParams};
use crate::dem::neighbor::WallSlot;
use crate::dem::wall::Wall;

/// A material pair's parameters in lane form (one value per lane): what the law needs
/// before the contact's effective mass sets its dashpots.
#[derive(Clone, Copy)]
struct PairLanes<T> {
    kn: T,
    ks: T,
    mu: T,
    /// `2·β·sqrt(k)`, normal and tangential: the dashpots are these times `sqrt(m_eff)`.
    cn_coef: T,
    cs_coef: T,
    /// `−1/ks`.
    neg_inv_ks: T,
}

impl<T: Real> PairLanes<T> {
    /// The law's parameters for a contact of effective mass `m_eff` (given as its square root).
    #[inline(always)]
    fn law(&self, sqrt_m_eff: T) -> LawParams<T> {
        LawParams {
            kn: self.kn,
            ks: self.ks,
            mu: self.mu,
            cn: self.cn_coef * sqrt_m_eff,
            cs: self.cs_coef * sqrt_m_eff,
            neg_inv_ks: self.neg_inv_ks,
        }
    }
}

/// Geometry and law of sphere–sphere contacts, for one contact or a group of lanes at a time:
/// force on `a`, torques on `a` and `b` about their centres, updated history.
#[inline(always)]
fn sphere_pair<T: Real>(
    a: &KinLanes<T>,
    b: &KinLanes<T>,
    xi: V3<T>,
    pair: &PairLanes<T>,
    dt: T,
    law: NormalDashpot,
) -> [V3<T>; 4] {
    let zero = T::splat(0.0);
    let d = a.pos - b.pos;
    let dist2 = d.dot(d);
    let dist = dist2.sqrt();
    let apart = dist2.gt(zero);
    let inv = T::splat(1.0) / T::select(apart, dist, T::splat(1.0));
    let n = V3::select(apart, d.scale(inv), V3::new(zero, zero, T::splat(1.0)));
    let overlap = a.radius + b.radius - dist;
    let arm_a = n.scale(-(a.radius - T::splat(0.5) * overlap));
    // Arm of the contact point from the partner's centre.
    let arm_b = arm_a + d;
    let v_rel = (a.vel + a.omega.cross(arm_a)) - (b.vel + b.omega.cross(arm_b));
    // Dashpots from the effective mass: c = 2·β·sqrt(k)·sqrt(m_eff).
    let p = pair.law(sqrt_effective_mass(a.inv_mass + b.inv_mass));
    let (f, xi_new) = spring_dashpot(n, overlap, v_rel, xi, &p, dt, law);
    [f, arm_a.cross(f), arm_b.cross(f), xi_new]
}

/// One sphere pair's contact force now, from its stored history and without advancing it
/// (the law at a step of zero): the force on `a` and the contact point's arm from `a`'s
/// centre, or `None` when the spheres do not touch. For measurements between steps.
pub(crate) fn pair_force_now(
    a: &SphereKin,
    b: &SphereKin,
    xi: Vec3,
    p: &PairParams,
    law: NormalDashpot,
) -> Option<(Vec3, Vec3)> {
    let d = a.pos - b.pos;
    if d.norm() >= a.radius + b.radius {
        return None;
    }
    let v3 = |v: Vec3| V3::new(v.x, v.y, v.z);
    let k = |s: &SphereKin| KinLanes {
        pos: v3(s.pos),
        radius: s.radius,
        vel: v3(s.vel),
        omega: v3(s.omega),
        inv_mass: s.inv_mass,
    };
    let pair = PairLanes {
        kn: p.kn,
        ks: p.ks,
        mu: p.mu,
        cn_coef: p.normal_dashpot_coef,
        cs_coef: p.tangential_dashpot_coef,
        neg_inv_ks: p.neg_inv_ks,
    };
    let [f, ..] = sphere_pair(&k(a), &k(b), v3(xi), &pair, 0.0, law);
    let dist = d.norm();
    let n = if dist > 0.0 { d / dist } else { Vec3::z() };
    let overlap = a.radius + b.radius - dist;
    Some((Vec3::new(f.x, f.y, f.z), -n * (a.radius - 0.5 * overlap)))
}

/// The parameters of the material pairs `params` (one per lane) in lane form.
#[inline(always)]
fn pair_lanes<const N: usize>(params: &[PairParams; N]) -> PairLanes<Lanes<N>> {
    let lanes = |c: fn(&PairParams) -> f64| Lanes(std::array::from_fn(|l| c(&params[l])));
    PairLanes {
        kn: lanes(|p| p.kn),
        ks: lanes(|p| p.ks),
        mu: lanes(|p| p.mu),
        cn_coef: lanes(|p| p.normal_dashpot_coef),
        cs_coef: lanes(|p| p.tangential_dashpot_coef),
        neg_inv_ks: lanes(|p| p.neg_inv_ks),
    }
}

/// The one material pair's parameters in lane form when a world has a single material (the
/// common case), computed once per pass rather than once per group.
fn uniform_pair_lanes<const N: usize>(materials: &MaterialTable) -> Option<PairLanes<Lanes<N>>> {
    (materials.len() == 1).then(|| pair_lanes(&[*materials.pair(0, 0); N]))
}

/// `items` in groups of `N`, each with how many of its items are real: the full groups, then
/// a short one padded with copies of its last item (whose results the caller drops). One
/// loop body serves both, so that it is compiled once, inside the caller's instruction set.
#[inline(always)]
fn padded_groups<T: Copy, const N: usize>(items: &[T]) -> impl Iterator<Item = ([T; N], usize)> {
    let full = items.chunks_exact(N);
    let rest = full.remainder();
    let short = rest.last().map(|&last| {
        let group: [T; N] = std::array::from_fn(|l| rest.get(l).copied().unwrap_or(last));
        (group, rest.len())
    });
    full.map(|g| (<[T; N]>::try_from(g).expect("a chunk of N"), N))
        .chain(short)
}

/// Phase 2 of a block: the law on the touching pairs, `N` at a time; results are applied in
/// pair order, so the sums are the same as one at a time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn touching_pairs_lanes<const N: usize>(
    touching: &[u32],
    owner: &[u32],
    partner: &[u32],
    xis: &mut [Vec3],
    ps: usize,
    (lo, hi): (usize, usize),
    sums: &mut [SphereSum],
    cross: &mut Vec<CrossEntry>,
    inp: &ForceInput,
    gather: impl Fn(&GroupRefs<N>) -> Gathered<N>,
    rows: impl Fn(&Results<N>) -> Rows<N>,
) {
    if touching.is_empty() {
        return;
    }
    let kin = inp.kin;
    assert!(owner.len() == partner.len() && hi - lo <= sums.len());
    let uniform = uniform_pair_lanes::<N>(inp.materials);
    // Every index is checked here, before the groups, by folds over the run's arrays (which
    // vectorise): the touching pairs lie in the block's arrays, and every listed pair from
    // the least touching one to the greatest has its owner in the block and its partner in
    // `kin`. The groups below then load and store without checks of their own (checks of
    // each lane's indices would be a sizeable share of phase 2's instructions).
    let pairs = owner.len().min(ps + xis.len());
    let (least, most) = touching
        .iter()
        .fold((u32::MAX, 0u32), |(a, b), &k| (a.min(k), b.max(k)));
    assert!(
        least as usize >= ps && (most as usize) < pairs,
        "a touching pair's index lies outside the block's arrays"
    );
    let span = least as usize..most as usize + 1;
    let (own_least, own_most, par_most) = owner[span.clone()]
        .iter()
        .zip(&partner[span])
        .fold((u32::MAX, 0u32, 0u32), |(a, b, c), (&i, &j)| {
            (a.min(i), b.max(i), c.max(j))
        });
    assert!(
        own_least as usize >= lo
            && (own_most as usize) < hi.min(kin.len())
            && (par_most as usize) < kin.len(),
        "a touching pair's index lies outside the block's arrays"
    );
    for (ks, len) in padded_groups::<_, N>(touching) {
        // SAFETY (every unchecked access of the group): each k is a touching pair, so
        // ps <= k < pairs <= owner.len() = partner.len() and k - ps < xis.len(); its owner i
        // satisfies lo <= i < hi <= lo + sums.len() and i < kin.len(), its partner j < kin.len():
        // all checked above.
        let idx: [(usize, usize, usize); N] = std::array::from_fn(|l| {
            let k = ks[l] as usize;
            let (i, j) = unsafe { (*owner.get_unchecked(k), *partner.get_unchecked(k)) };
            (i as usize, j as usize, k - ps)
        });
        let refs = unsafe {
            GroupRefs {
                owner: std::array::from_fn(|l| kin.get_unchecked(idx[l].0)),
                partner: std::array::from_fn(|l| kin.get_unchecked(idx[l].1)),
                xi: std::array::from_fn(|l| xis.get_unchecked(idx[l].2)),
            }
        };
        // Gather the group into lanes (`gather`: column by column, or whole rows transposed
        // with AVX2).
        let (a, b, xi) = gather(&refs);
        let pair = uniform.unwrap_or_else(|| {
            pair_lanes(&std::array::from_fn(|l| {
                *inp.materials
                    .pair(inp.material[idx[l].0], inp.material[idx[l].1])
            }))
        });
        let out = sphere_pair(&a, &b, xi, &pair, Lanes::splat(inp.dt_s), inp.law);
        // One contact after the other: force and torque on the owner, on the partner (or its
        // cross share), the history.
        let lane_rows = rows(&out);
        for (&(i, j, k), [f, ta, tb, xn]) in idx.iter().zip(&lane_rows).take(len) {
            unsafe {
                *xis.get_unchecked_mut(k) = Vec3::new(xn[0], xn[1], xn[2]);
                sums.get_unchecked_mut(i - lo).add_rows(f, ta);
            }
            if (lo..hi).contains(&j) {
                // SAFETY: lo <= j < hi <= lo + sums.len().
                unsafe { sums.get_unchecked_mut(j - lo).sub_rows(f, tb) };
            } else {
                cross.push(CrossEntry {
                    sphere: j as u32,
                    force: -Vec3::new(f[0], f[1], f[2]),
                    torque: -Vec3::new(tb[0], tb[1], tb[2]),
                });
            }
        }
    }
}

/// The law on a block's touching wall contacts, `N` at a time, applied in slot order (so the
/// sums are the same as one at a time): each slot's force and history, the sphere's force and
/// torque (`bs`: the block's sums, from sphere `lo`). `side` gathers the spheres' kinematics
/// and `rows` turns the results into rows, as for the pairs.
#[inline(always)]
pub(super) fn wall_contacts_lanes<const N: usize>(
    touch: &[WallTouch],
    slots: &mut [WallSlot],
    lo: usize,
    bs: &mut [SphereSum],
    inp: &ForceInput,
    side: impl Fn(&[&SphereKin; N]) -> KinLanes<Lanes<N>>,
    rows: impl Fn(&Results<N>) -> Rows<N>,
) {
    if touch.is_empty() {
        return;
    }
    let kin = inp.kin;
    // Every index is checked here, in one plain loop, so that the groups below load and store
    // without checks: each touching contact's slot, and that slot's sphere (in the block and
    // in `kin`) and wall.
    let (slots_exist, least_sphere, most_sphere, most_wall) =
        touch
            .iter()
            .fold(
                (true, u32::MAX, 0u32, 0u32),
                |(ok, a, b, c), t| match slots.get(t.slot as usize) {
                    Some(s) => (ok, a.min(s.sphere), b.max(s.sphere), c.max(s.wall)),
                    None => (false, a, b, c),
                },
            );
    assert!(
        slots_exist
            && least_sphere as usize >= lo
            && (most_sphere as usize) < (lo + bs.len()).min(kin.len())
            && (most_wall as usize) < inp.walls.len(),
        "a wall contact's index lies outside the block's arrays"
    );
    let uniform = uniform_pair_lanes::<N>(inp.materials);
    // Most walls stand still (a floor, a container): then no lane's wall velocity is gathered.
    let walls_still = inp
        .walls
        .iter()
        .all(|w| w.velocity_mps.iter().all(|c| c.to_bits() == 0));
    for (group, len) in padded_groups::<_, N>(touch) {
        // SAFETY (every unchecked access of the group): slots, spheres and walls checked above.
        let slot: [&WallSlot; N] =
            std::array::from_fn(|l| unsafe { slots.get_unchecked(group[l].slot as usize) });
        let sphere: [usize; N] = std::array::from_fn(|l| slot[l].sphere as usize);
        let wall: [&Wall; N] =
            std::array::from_fn(|l| unsafe { inp.walls.get_unchecked(slot[l].wall as usize) });
        macro_rules! lanes {
            ($l:ident => $e:expr) => {
                Lanes::<N>(std::array::from_fn(|$l| $e))
            };
        }
        let n = V3::new(
            lanes!(l => group[l].normal.x),
            lanes!(l => group[l].normal.y),
            lanes!(l => group[l].normal.z),
        );
        let overlap = lanes!(l => group[l].overlap_m);
        let k = side(&std::array::from_fn(|l| unsafe {
            kin.get_unchecked(sphere[l])
        }));
        let wall_vel = if walls_still {
            V3::new(Lanes::splat(0.0), Lanes::splat(0.0), Lanes::splat(0.0))
        } else {
            V3::new(
                lanes!(l => wall[l].velocity_mps.x),
                lanes!(l => wall[l].velocity_mps.y),
                lanes!(l => wall[l].velocity_mps.z),
            )
        };
        let xi = V3::new(
            lanes!(l => slot[l].xi.x),
            lanes!(l => slot[l].xi.y),
            lanes!(l => slot[l].xi.z),
        );
        let pair = uniform.unwrap_or_else(|| {
            pair_lanes(&std::array::from_fn(|l| {
                *inp.materials
                    .pair(inp.material[sphere[l]], wall[l].material)
            }))
        });
        // The wall does not move under forces: m_eff is the sphere's mass.
        let p = pair.law(sqrt_effective_mass(k.inv_mass));
        let arm = n.scale(-(k.radius - Lanes::splat(0.5) * overlap));
        let v_rel = (k.vel + k.omega.cross(arm)) - wall_vel;
        let (f, xn) = spring_dashpot(n, overlap, v_rel, xi, &p, Lanes::splat(inp.dt_s), inp.law);
        let tq = arm.cross(f);
        // Rows come in fours (the pairs' force, two torques, history): the history fills
        // the fourth place, which is not read.
        let lane_rows = rows(&[f, tq, xn, xn]);
        for (t, [f, tq, xn, _]) in group.iter().zip(&lane_rows).take(len) {
            let slot = unsafe { slots.get_unchecked_mut(t.slot as usize) };
            slot.xi = Vec3::new(xn[0], xn[1], xn[2]);
            slot.force = Vec3::new(f[0], f[1], f[2]);
            unsafe {
                bs.get_unchecked_mut(slot.sphere as usize - lo)
                    .add_rows(f, tq)
            };
        }
    }
}

/// Rolling resistance ([`rolling_resistance`]) on a run's touching pairs, one contact after
/// the other in pair order (after the law, so the sums stay those of one order): the torque
/// `M` on the owner, `−M` on the partner (or its cross share), the rotation stored in `rolls`
/// (indexed from pair `ps`). The normal force is the law's, `kn·δ − cn·vn` (clipped at zero
/// without tension). A pair without rolling friction is left alone (its rotation stays zero).
#[allow(clippy::too_many_arguments)]
pub(super) fn rolling_pairs(
    touching: &[u32],
    owner: &[u32],
    partner: &[u32],
    rolls: &mut [Vec3],
    ps: usize,
    (lo, hi): (usize, usize),
    sums: &mut [SphereSum],
    cross: &mut Vec<CrossEntry>,
    inp: &ForceInput,
) {
    let v3 = |v: Vec3| V3::new(v.x, v.y, v.z);
    for &k in touching {
        let k = k as usize;
        let (i, j) = (owner[k] as usize, partner[k] as usize);
        let p = inp.materials.pair(inp.material[i], inp.material[j]);
        if p.mu_r == 0.0 {
            continue;
        }
        let (a, b) = (&inp.kin[i], &inp.kin[j]);
        let d = a.pos - b.pos;
        let dist = d.norm();
        if dist == 0.0 {
            continue;
        }
        let n = d / dist;
        let overlap = a.radius + b.radius - dist;
        let arm_a = -n * (a.radius - 0.5 * overlap);
        let arm_b = arm_a + d;
        let v_rel = (a.vel + a.omega.cross(&arm_a)) - (b.vel + b.omega.cross(&arm_b));
        let sqrt_m = sqrt_effective_mass(a.inv_mass + b.inv_mass);
        let mut fn_mag = p.kn * overlap - p.normal_dashpot_coef * sqrt_m * v_rel.dot(&n);
        if inp.law == NormalDashpot::NoTension {
            fn_mag = fn_mag.max(0.0);
        }
        let r = a.radius * b.radius / (a.radius + b.radius);
        let m = rolling_torque(
            p,
            r,
            sqrt_m,
            v3(n),
            v3(a.omega - b.omega),
            fn_mag,
            &mut rolls[k - ps],
            inp.dt_s,
        );
        sums[i - lo].add_torque(&m);
        if (lo..hi).contains(&j) {
            sums[j - lo].add_torque(&-m);
        } else {
            cross.push(CrossEntry {
                sphere: j as u32,
                force: Vec3::zeros(),
                torque: -m,
            });
        }
    }
}

/// Rolling resistance on a block's touching wall contacts (after the law, whose normal force
/// they take from the slot): the wall does not turn, `R*` is the sphere's radius and `m_eff`
/// its mass.
pub(super) fn rolling_walls(
    touch: &[WallTouch],
    slots: &mut [WallSlot],
    lo: usize,
    bs: &mut [SphereSum],
    inp: &ForceInput,
) {
    let v3 = |v: Vec3| V3::new(v.x, v.y, v.z);
    for t in touch {
        let slot = &mut slots[t.slot as usize];
        let i = slot.sphere as usize;
        let wall = &inp.walls[slot.wall as usize];
        let p = inp.materials.pair(inp.material[i], wall.material);
        if p.mu_r == 0.0 {
            continue;
        }
        let a = &inp.kin[i];
        let fn_mag = slot.force.dot(&t.normal);
        let sqrt_m = sqrt_effective_mass(a.inv_mass);
        let m = rolling_torque(
            p,
            a.radius,
            sqrt_m,
            v3(t.normal),
            v3(a.omega),
            fn_mag,
            &mut slot.roll,
            inp.dt_s,
        );
        bs[i - lo].add_torque(&m);
    }
}

/// The rolling torque of one contact of pair parameters `p`, effective radius `r` and
/// `sqrt(m_eff)`, its rotation `roll` updated.
#[allow(clippy::too_many_arguments)]
fn rolling_torque(
    p: &PairParams,
    r: f64,
    sqrt_m: f64,
    n: V3<f64>,
    omega_rel: V3<f64>,
    fn_mag: f64,
    roll: &mut Vec3,
    dt: f64,
) -> Vec3 {
    let kr = p.rolling_stiffness_coef * r * r;
    let params = RollingParams {
        kr,
        cr: p.rolling_dashpot_coef * r * r * sqrt_m,
        cap_arm: p.mu_r * r,
        neg_inv_kr: -1.0 / kr,
    };
    let (m, th) = rolling_resistance(
        n,
        omega_rel,
        V3::new(roll.x, roll.y, roll.z),
        fn_mag,
        &params,
        dt,
    );
    *roll = Vec3::new(th.x, th.y, th.z);
    Vec3::new(m.x, m.y, m.z)
}

#[cfg(test)]
mod tests {
    use super::super::dispatch::{Kernel, touching_pairs_on};
    use super::super::test_support::{awake_input, material, scan_case, vector_kernels};
    use super::*;
    use crate::dem::material::MaterialId;

    /// A touching pair whose partner lies past the end of the kinematics, or one whose
    /// history slot lies past the histories, is refused with a panic before the gather, in
    /// every variant (their loads and stores rely on those checks).
    #[test]
    fn touching_pair_past_the_end_is_refused() {
        let (kin, owner, partner) = scan_case(5, 12);
        let mut far_partner = partner.clone();
        far_partner[10] = kin.len() as u32 + 5;
        let mut materials = MaterialTable::default();
        materials.add(material("a", 1e5, 0.3)).unwrap();
        let ids = vec![0 as MaterialId; kin.len()];
        let inp = awake_input(&kin, &ids, &materials, &[], NormalDashpot::NoTension);
        let mut kernels = vector_kernels();
        kernels.push(Kernel::Portable);
        let cases = [("partner", &far_partner, 12), ("history", &partner, 11)];
        let touching: Vec<u32> = (0..12).collect();
        for kernel in kernels {
            for &(what, partner, histories) in &cases {
                let refused = std::panic::catch_unwind(|| {
                    let (mut xis, mut cross) = (vec![Vec3::zeros(); histories], Vec::new());
                    let mut sums = vec![SphereSum::default(); 64];
                    // SAFETY: `vector_kernels` lists only what the processor supports.
                    unsafe {
                        touching_pairs_on(
                            kernel,
                            &touching,
                            &owner,
                            partner,
                            &mut xis,
                            0,
                            (0, 64),
                            &mut sums,
                            &mut cross,
                            &inp,
                        )
                    };
                });
                let message = refused.expect_err("the bad pair was used");
                assert_eq!(
                    message.downcast_ref::<&str>().copied(),
                    Some("a touching pair's index lies outside the block's arrays"),
                    "{kernel:?}, bad {what}"
                );
            }
        }
    }
}
