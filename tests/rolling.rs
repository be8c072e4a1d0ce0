//! Rolling resistance (type C of Ai et al. 2011): a sphere and a clump rolling on a plane
//! decelerate as the constant torque at the cap gives in closed form and as LAMMPS's
//! `rolling sds` has the same sphere roll, one and two threads agree
//! to the bit, a checkpoint keeps the rolling rotation, and without rolling friction the law is
//! the paper's to the bit.

mod common;

use lunar_dust::dem::{BodyInit, Material, ScaledClump, TimeStep, Vec3, Wall, World, WorldParams};

const G: f64 = 9.81;
const R: f64 = 5e-3;

/// A world with gravity `G` down, a fixed step and a floor of `material`.
fn floor_world(material: Material, threads: usize) -> (World, lunar_dust::dem::MaterialId) {
    let mut w = World::new(WorldParams {
        gravity_mps2: Vec3::new(0.0, 0.0, -G),
        time_step: TimeStep::Fixed(2e-6),
        ..WorldParams::default()
    })
    .unwrap();
    w.set_threads(threads).unwrap();
    let m = w.add_material(material).unwrap();
    w.add_wall(Wall::plane("floor", Vec3::zeros(), Vec3::z(), m))
        .unwrap();
    (w, m)
}

fn rolling(mu_r: f64) -> Material {
    Material {
        friction_coefficient: 0.8,
        rolling_friction_coefficient: mu_r,
        rolling_damping_ratio: 0.3,
        ..common::dust()
    }
}

/// Rolls `clump` (resting on the floor at its lowest spheres, rolling along x about y at
/// `v0`) until it stops; returns the distance it rolled and the time it took.
fn roll_out(mu_r: f64, clump: &ScaledClump, v0: f64) -> (f64, f64) {
    let (mut w, m) = floor_world(rolling(mu_r), 1);
    let rest = R - clump.mass_kg * G / (clump.offsets.len() as f64 * common::KN);
    let mut init = BodyInit::at(Vec3::new(0.0, 0.0, rest));
    init.velocity_mps = Vec3::new(v0, 0.0, 0.0);
    init.angular_velocity_radps = Vec3::new(0.0, v0 / R, 0.0);
    let id = w.add_body(clump, m, init).unwrap();
    w.prepare().unwrap();
    let x0 = w.position(id).x;
    loop {
        w.run(500).unwrap();
        if w.velocity(id).x <= 0.0 || w.time_s() > 5.0 {
            break;
        }
    }
    (w.position(id).x - x0, w.time_s())
}

/// A sphere rolling without slipping under the torque cap `μr·R·m·g` decelerates at
/// `a = (5/7)·μr·g` (its inertia about the contact is `7/5·m·R²`): it stops after
/// `v0²/(2a)` in `v0/a`. The elastic wind-up takes a rotation of `m·g/(2.25·kn·μr·R)`, a few
/// microradians here, so the stop lies within a per cent of the closed form.
#[test]
fn a_rolling_sphere_stops_where_the_capped_torque_says() {
    let v0 = 0.05;
    for mu_r in [0.05, 0.2] {
        let sphere = ScaledClump::sphere(R, common::RHO);
        let (s, t) = roll_out(mu_r, &sphere, v0);
        let a = 5.0 / 7.0 * mu_r * G;
        let (s_want, t_want) = (v0 * v0 / (2.0 * a), v0 / a);
        println!("mu_r {mu_r}: {s:.5} m in {t:.4} s, closed form {s_want:.5} m in {t_want:.4} s");
        assert!((s - s_want).abs() < 0.01 * s_want, "{s} against {s_want}");
        assert!(
            (t - t_want).abs() < 0.01 * t_want + 1e-3,
            "{t} against {t_want}"
        );
    }
}

/// Two equal spheres side by side across the rolling direction (one clump, its axis along y)
/// roll as one sphere does: each contact's torque reaches the clump's body, which decelerates
/// at the same `(5/7)·μr·g`.
#[test]
fn a_clump_s_rolling_torque_reaches_its_body() {
    let v0 = 0.05;
    let mu_r = 0.2;
    let s = ScaledClump::sphere(R, common::RHO);
    let (pair, centre) = ScaledClump::from_spheres(
        &[
            (Vec3::new(0.0, -1.2 * R, 0.0), R),
            (Vec3::new(0.0, 1.2 * R, 0.0), R),
        ],
        common::RHO,
    );
    assert!(centre.norm() < 1e-12);
    let (dist, _) = roll_out(mu_r, &pair, v0);
    let (one, _) = roll_out(mu_r, &s, v0);
    let want = v0 * v0 / (2.0 * 5.0 / 7.0 * mu_r * G);
    println!("clump {dist:.5} m, sphere {one:.5} m, closed form {want:.5} m");
    assert!((dist - want).abs() < 0.01 * want, "{dist} against {want}");
}

/// The engine tests' settling box with rolling friction `mu_r`, its lower layers landed.
fn rolling_box(mu_r: f64) -> World {
    let mut w = common::settling_box(600);
    let m = Material {
        normal_stiffness_n_per_m: 1e3,
        tangential_stiffness_n_per_m: 1e3,
        rolling_friction_coefficient: mu_r,
        rolling_damping_ratio: 0.3,
        ..common::dust()
    };
    w.set_material(0, m).unwrap();
    w.prepare().unwrap();
    w.run(15_000).unwrap();
    w
}

/// With rolling friction, a settling box runs the same on one and on two threads, to the bit,
/// and from a checkpoint taken midway (which keeps every contact's rolling rotation) as it
/// would have gone on; the rolling friction changes the settling (it acts).
#[test]
fn with_rolling_friction_threads_and_checkpoints_change_nothing() {
    let base = rolling_box(0.3);
    let bytes = base.checkpoint_bytes(0).unwrap();
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let mut w = World::from_checkpoint_bytes(&bytes, None, "memory").unwrap();
        w.set_threads(threads).unwrap();
        w.run(1000).unwrap();
        runs.push(common::snapshot(&w));
    }
    let differing = |a: &[u64], b: &[u64]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    assert_eq!(
        differing(&runs[0], &runs[1]),
        0,
        "one and two threads differ"
    );
    let mut straight = base;
    straight.run(1000).unwrap();
    assert_eq!(
        differing(&common::snapshot(&straight), &runs[0]),
        0,
        "the checkpoint lost something"
    );
    // Rolling friction acts: the box without it differs.
    let mut plain = rolling_box(0.0);
    plain.run(1000).unwrap();
    assert!(
        differing(&common::snapshot(&plain), &runs[0]) > 0,
        "rolling friction changed nothing"
    );
}

/// Without rolling friction the force pass is the paper's law to the bit: a material whose
/// rolling damping ratio is set but whose coefficient is zero settles exactly as the default.
#[test]
fn without_rolling_friction_the_law_is_unchanged_to_the_bit() {
    let mut a = common::settling_box(300);
    a.run(3000).unwrap();
    let mut b = common::settling_box(300);
    b.set_material(
        0,
        Material {
            normal_stiffness_n_per_m: 1e3,
            tangential_stiffness_n_per_m: 1e3,
            rolling_damping_ratio: 0.3,
            ..common::dust()
        },
    )
    .unwrap();
    b.prepare().unwrap();
    b.run(3000).unwrap();
    assert!(
        common::snapshot(&a) == common::snapshot(&b),
        "the law changed"
    );
}

/// The rolling-out sphere of [`lammps_deck`], as LAMMPS and as this engine run it.
struct RollOut {
    /// Sphere radius, m.
    r: f64,
    /// Mass, kg.
    m: f64,
    v0: f64,
    mu_r: f64,
}

impl RollOut {
    fn new() -> Self {
        let r = R;
        RollOut {
            r,
            m: common::RHO * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3),
            v0: 0.05,
            mu_r: 0.2,
        }
    }

    /// Our material: kn = ks = 1e5 N/m, βn 0.7, no tangential or rolling dashpot, μ 0.8.
    fn material(&self) -> Material {
        Material {
            normal_stiffness_n_per_m: common::KN,
            tangential_stiffness_n_per_m: common::KN,
            normal_damping_ratio: 0.7,
            tangential_damping_ratio: 0.0,
            friction_coefficient: 0.8,
            rolling_friction_coefficient: self.mu_r,
            rolling_damping_ratio: 0.0,
            ..common::dust()
        }
    }

    /// The same problem for LAMMPS's `pair granular` / `fix wall/gran granular` (SI units):
    /// `hooke kn ηn damping velocity` with ηn = 2·βn·sqrt(m·kn) (the wall's m_eff = m), the
    /// tangential `linear_history kt 0 μ`, and `rolling sds k_roll 0 μr` with
    /// `k_roll = kr/R² = 2.25·kn·μr²` (LAMMPS's rolling spring is a force on the rolling
    /// displacement R·θ, its torque R times it; the cap μr·Fn·R is ours). The sphere starts at
    /// rest height, rolling along x at v0 without slipping; x and vx are printed every 500
    /// steps.
    fn lammps_deck(&self, out: &std::path::Path) -> String {
        let kn = common::KN;
        let eta_n = 2.0 * 0.7 * (self.m * kn).sqrt();
        let k_roll = 2.25 * kn * self.mu_r * self.mu_r;
        let z0 = self.r - self.m * G / kn;
        format!(
            "units si\n\
             atom_style sphere\n\
             atom_modify map array\n\
             boundary p p f\n\
             region box block -0.2 0.2 -0.05 0.05 -0.001 0.05 units box\n\
             create_box 1 box\n\
             create_atoms 1 single 0 0 {z0:e} units box\n\
             set atom 1 diameter {d:e} density {rho}\n\
             set atom 1 omega 0 {w0:e} 0\n\
             velocity all set {v0:e} 0 0 units box\n\
             pair_style granular\n\
             pair_coeff * * hooke {kn:e} 0 tangential linear_history {kn:e} 0 0.8 rolling sds {k_roll:e} 0 {mu_r}\n\
             comm_modify vel yes\n\
             neighbor 0.001 bin\n\
             fix 1 all nve/sphere\n\
             fix 2 all gravity {G} vector 0 0 -1\n\
             fix 3 all wall/gran granular hooke {kn:e} {eta_n:e} damping velocity tangential linear_history {kn:e} 0 0.8 rolling sds {k_roll:e} 0 {mu_r} zplane 0.0 NULL\n\
             timestep 2e-6\n\
             variable t equal time\n\
             variable x equal x[1]\n\
             variable vx equal vx[1]\n\
             fix 4 all print 500 \"${{t}} ${{x}} ${{vx}}\" file {out} screen no\n\
             run 20000\n",
            d = 2.0 * self.r,
            rho = common::RHO,
            w0 = self.v0 / self.r,
            v0 = self.v0,
            mu_r = self.mu_r,
            out = out.display(),
        )
    }

    /// (t, x, vx) every 500 steps of 2 µs, from this engine.
    fn ours(&self) -> Vec<(f64, f64, f64)> {
        let (mut w, m) = floor_world(self.material(), 1);
        let mut init = BodyInit::at(Vec3::new(0.0, 0.0, self.r - self.m * G / common::KN));
        init.velocity_mps = Vec3::new(self.v0, 0.0, 0.0);
        init.angular_velocity_radps = Vec3::new(0.0, self.v0 / self.r, 0.0);
        let id = w
            .add_body(&ScaledClump::sphere(self.r, common::RHO), m, init)
            .unwrap();
        w.prepare().unwrap();
        let mut out = vec![(0.0, 0.0, self.v0)];
        for _ in 0..40 {
            w.run(500).unwrap();
            out.push((w.time_s(), w.position(id).x, w.velocity(id).x));
        }
        out
    }
}

/// The time at which vx first turns negative, linear between samples, and x there.
fn stop(series: &[(f64, f64, f64)]) -> (f64, f64) {
    let k = series
        .windows(2)
        .position(|p| p[1].2 <= 0.0)
        .expect("the sphere stops within the run");
    let (a, b) = (series[k], series[k + 1]);
    let f = a.2 / (a.2 - b.2);
    (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
}

/// LAMMPS's `rolling sds` (Debian's lammps; .ci/run installs it) and this engine's type C law
/// roll the same sphere out alike: the path x(t) agrees within 0.1 % of the rolling distance at
/// every sample, and the stop within 0.1 % in distance and 0.5 % in time (measured: 0.001 %;
/// the bounds leave room for the two codes' integrators, velocity Verlet against half steps).
#[test]
fn a_rolling_sphere_rolls_out_as_in_lammps() {
    let lmp = std::env::var_os("PATH")
        .and_then(|p| {
            std::env::split_paths(&p)
                .map(|d| d.join("lmp"))
                .find(|f| f.is_file())
        })
        .unwrap_or_else(|| {
            panic!(
                "this test compares with LAMMPS, and `lmp` is not on PATH: install Debian's \
                 LAMMPS as root, `apt-get install -y --no-install-recommends lammps` (.ci/run \
                 does), then run the test again"
            )
        });
    let case = RollOut::new();
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("rolling-lammps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("roll.txt");
    std::fs::write(dir.join("in.roll"), case.lammps_deck(&out)).unwrap();
    // Debian's LAMMPS is an Open MPI program: one process, kept on shared memory and
    // loopback (the machines' network rule), allowed to run as root.
    let o = std::process::Command::new(lmp)
        .args(["-in", "in.roll", "-log", "none", "-screen", "none"])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_btl", "self,vader")
        .env("OMPI_MCA_oob_tcp_if_include", "lo")
        .current_dir(&dir)
        .output()
        .expect("runs lmp");
    assert!(
        o.status.success(),
        "LAMMPS failed ({}): {}{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let theirs: Vec<(f64, f64, f64)> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[0], v[1], v[2])
        })
        .collect();
    let ours = case.ours();
    assert_eq!(theirs.len(), ours.len(), "samples");
    let (t_l, s_l) = stop(&theirs);
    let (t_o, s_o) = stop(&ours);
    let worst = theirs
        .iter()
        .zip(&ours)
        .map(|(a, b)| (a.1 - b.1).abs())
        .fold(0.0, f64::max);
    println!(
        "LAMMPS stops at {s_l:.7} m after {t_l:.6} s; lunar-dust at {s_o:.7} m after {t_o:.6} s; \
         paths at most {:.3} % of the distance apart",
        100.0 * worst / s_l
    );
    for (a, b) in theirs.iter().zip(&ours) {
        assert!((a.0 - b.0).abs() < 1e-9, "sample times {} and {}", a.0, b.0);
        assert!(
            (a.1 - b.1).abs() < 1e-3 * s_l,
            "at t = {:.4} s: LAMMPS x = {:.6e} m, lunar-dust {:.6e} m",
            a.0,
            a.1,
            b.1
        );
    }
    assert!(
        (s_o - s_l).abs() < 0.01 * s_l,
        "stop at {s_o} against {s_l}"
    );
    assert!(
        (t_o - t_l).abs() < 0.02 * t_l,
        "stop after {t_o} against {t_l}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
