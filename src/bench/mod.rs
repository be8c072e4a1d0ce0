//! The standard throughput benchmark ("settle", `docs/benchmark.md`): monodisperse
//! spheres of radius 1 mm in a 0.1 m × 0.1 m box under lunar gravity, starting at rest from the
//! bottom N spheres of a settled bed, with the same parameters the LAMMPS deck uses. The bed is
//! embedded in the binary, so the benchmark runs anywhere.

pub mod atlas;
pub mod predict;
pub mod triaxial;

use std::io::Read;
use std::time::Instant;

use serde::Serialize;

use crate::dem::{
    BodyInit, DemError, DemResult, Material, NormalDashpot, TimeStep, Vec3, Wall, World,
    WorldParams,
};

/// The settled bed of 100 000 spheres (`x y z` per line, metres), gzip.
pub const BED_GZ: &[u8] = include_bytes!("../../data/bench/bed100k.xyz.gz");

/// Sphere radius, m.
pub const RADIUS_M: f64 = 1.0e-3;
/// Grain density, kg/m³.
pub const DENSITY: f64 = 2770.0;
/// Contact stiffness (normal and tangential), N/m.
pub const STIFFNESS: f64 = 1.0e5;
/// Box side, m.
pub const BOX_M: f64 = 0.1;

/// One row of the benchmark table.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// Spheres.
    pub n: usize,
    /// Threads.
    pub threads: usize,
    /// Timed steps.
    pub steps: u64,
    /// Wall time of the timed steps, s.
    pub wall_s: f64,
    /// n·steps / wall_s.
    pub sphere_steps_per_s: f64,
    /// Mean sphere–sphere contacts per sphere at the end (2·touching pairs / n), as LAMMPS'
    /// `compute contact/atom`.
    pub contacts_per_sphere: f64,
    /// Peak resident memory of the process during the case, bytes (Linux VmHWM, reset before
    /// each case where the kernel allows).
    pub peak_memory_bytes: u64,
    /// Heap the world holds per sphere, bytes.
    pub world_bytes_per_sphere: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Fraction of timed wall time per stage: integrate, neighbour, contact forces, gather.
    pub stage_fractions: [f64; 4],
    /// Share of the machine's CPU time the hypervisor gave to other guests during the timed
    /// steps (Linux "steal", all CPUs), percent; None where unknown. A run with steal was
    /// disturbed: its threads lost time they never saw.
    pub steal_pct: Option<f64>,
    /// The contact law's variant that ran ([`crate::dem::forces::law_variant`]).
    pub law_variant: &'static str,
}

/// CPU time counters of the whole machine from `/proc/stat`'s first line, in clock ticks:
/// `(steal, total)`. Steal is the 8th field (`cpu user nice system idle iowait irq softirq
/// steal ...`); the total sums the first eight (guest time is already inside user).
pub fn parse_cpu_times(stat: &str) -> Option<(u64, u64)> {
    let line = stat.lines().next()?;
    let mut fields = line.split_whitespace();
    if fields.next()? != "cpu" {
        return None;
    }
    let ticks: Vec<u64> = fields
        .take(8)
        .map(|f| f.parse().ok())
        .collect::<Option<_>>()?;
    (ticks.len() == 8).then(|| (ticks[7], ticks.iter().sum()))
}

/// This machine's `(steal, total)` CPU ticks now (None off Linux or in a container without
/// `/proc/stat`).
pub fn cpu_times() -> Option<(u64, u64)> {
    parse_cpu_times(&std::fs::read_to_string("/proc/stat").ok()?)
}

/// Steal between two [`cpu_times`] readings, percent of all CPU time in between.
pub fn steal_pct(before: Option<(u64, u64)>, after: Option<(u64, u64)>) -> Option<f64> {
    let ((s0, t0), (s1, t1)) = (before?, after?);
    let total = t1.checked_sub(t0).filter(|&t| t > 0)?;
    Some(100.0 * s1.checked_sub(s0)? as f64 / total as f64)
}

/// Reads the embedded bed and returns the bottom `n` sphere centres (by z).
pub fn bed_subset(n: usize) -> DemResult<Vec<Vec3>> {
    let mut text = String::new();
    flate2::read::GzDecoder::new(BED_GZ)
        .read_to_string(&mut text)
        .map_err(|e| DemError::Io {
            path: "embedded bed100k.xyz.gz".into(),
            source: e,
        })?;
    let mut pts: Vec<Vec3> = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .filter_map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .filter_map(|t| t.parse().ok())
                .collect();
            (v.len() >= 3).then(|| Vec3::new(v[0], v[1], v[2]))
        })
        .collect();
    if n > pts.len() {
        return Err(DemError::InvalidParameter {
            name: "n".into(),
            value: n as f64,
            requirement: format!("the bed holds {} spheres", pts.len()),
        });
    }
    pts.sort_by(|a, b| a.z.total_cmp(&b.z));
    pts.truncate(n);
    Ok(pts)
}

/// Builds the benchmark world with the bottom `n` spheres.
pub fn settle_world(n: usize) -> DemResult<World> {
    let m = DENSITY * 4.0 / 3.0 * std::f64::consts::PI * RADIUS_M.powi(3);
    let params = WorldParams {
        gravity_mps2: Vec3::new(0.0, 0.0, -1.62),
        time_step: TimeStep::Fixed(0.2 * (m / STIFFNESS).sqrt()),
        // LAMMPS' gran/hooke/history without limit_damping lets the dashpot pull: same law.
        normal_dashpot: NormalDashpot::Tensile,
        skin_m: Some(0.2e-3),
        ..WorldParams::default()
    };
    let mut w = World::new(params)?;
    let mat = w.add_material(Material {
        name: "bench".into(),
        density_kg_per_m3: DENSITY,
        normal_stiffness_n_per_m: STIFFNESS,
        tangential_stiffness_n_per_m: STIFFNESS,
        friction_coefficient: 0.3,
        normal_damping_ratio: 0.7,
        tangential_damping_ratio: 0.0,
        rolling_friction_coefficient: 0.0,
        rolling_damping_ratio: 0.0,
    })?;
    for wall in Wall::container(Vec3::zeros(), Vec3::new(BOX_M, BOX_M, 1.0), true, mat) {
        w.add_wall(wall)?;
    }
    for p in bed_subset(n)? {
        w.add_sphere(RADIUS_M, mat, BodyInit::at(p))?;
    }
    w.sort_bodies_spatially();
    w.prepare()?;
    Ok(w)
}

fn reset_peak_rss() {
    // "5" resets the peak resident set size (Linux ≥ 4.0); harmless where unsupported.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Peak resident set size of this process, bytes (0 where unknown).
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(0)
}

/// Runs one case: `warm` untimed steps, then `steps` timed steps.
pub fn run_case(n: usize, threads: usize, warm: u64, steps: u64) -> DemResult<BenchRow> {
    reset_peak_rss();
    let mut w = settle_world(n)?;
    w.set_threads(threads)?;
    w.run(warm)?;
    w.reset_counters();
    let cpu_before = cpu_times();
    let t = Instant::now();
    w.run(steps)?;
    let wall_s = t.elapsed().as_secs_f64();
    let steal = steal_pct(cpu_before, cpu_times());
    let c = w.counters();
    let tot = c.total().as_secs_f64().max(1e-12);
    let f = |d: std::time::Duration| d.as_secs_f64() / tot;
    Ok(BenchRow {
        n,
        threads,
        steps,
        wall_s,
        sphere_steps_per_s: n as f64 * steps as f64 / wall_s,
        contacts_per_sphere: 2.0 * w.touching_pairs() as f64 / n as f64,
        peak_memory_bytes: peak_rss_bytes(),
        world_bytes_per_sphere: w.heap_bytes() as f64 / n as f64,
        dt_s: w.dt_s(),
        stage_fractions: [f(c.integrate), f(c.neighbor), f(c.contacts), f(c.gather)],
        steal_pct: steal,
        law_variant: crate::dem::forces::law_variant(),
    })
}

/// One row of the scaling table: the same problem on one thread and on `threads`, run in
/// alternating chunks of steps so that both see the same spells of the machine.
#[derive(Clone, Debug, Serialize)]
pub struct ScalingRow {
    /// Spheres.
    pub n: usize,
    /// Threads of the parallel world.
    pub threads: usize,
    /// Timed steps of each world.
    pub steps: u64,
    /// Sphere-steps per second on one thread.
    pub one_thread_sphere_steps_per_s: f64,
    /// Sphere-steps per second on `threads`.
    pub sphere_steps_per_s: f64,
    /// Wall time per step on one thread, µs.
    pub one_thread_step_us: f64,
    /// Wall time per step on `threads`, µs.
    pub step_us: f64,
    /// Time per step the one thread ran blocks, µs.
    pub one_thread_busy_us: f64,
    /// Time per step the leader and the helpers ran blocks, µs.
    pub leader_busy_us: f64,
    /// Summed over the helpers.
    pub helpers_busy_us: f64,
    /// The parallel world's busy time over the one thread's for the same work: how much
    /// slower each thread ran beside the others (1 = not at all).
    pub work_inflation: f64,
    /// Share of the parallel threads' time inside passes spent waiting for work.
    pub waiting_fraction: f64,
    /// Steal during the timed chunks, percent (see [`BenchRow::steal_pct`]).
    pub steal_pct: Option<f64>,
}

/// Runs `n` spheres on one thread and on `threads` side by side: both worlds get `warm`
/// untimed steps, then `steps` timed steps each in alternating chunks of `chunk`, so that a
/// slow spell of the machine falls on both.
pub fn scaling_case(
    n: usize,
    threads: usize,
    warm: u64,
    steps: u64,
    chunk: u64,
) -> DemResult<ScalingRow> {
    let mut worlds = [settle_world(n)?, settle_world(n)?];
    worlds[0].set_threads(1)?;
    worlds[1].set_threads(threads)?;
    for w in &mut worlds {
        w.run(warm)?;
        w.reset_counters();
    }
    let mut wall_s = [0.0; 2];
    let cpu_before = cpu_times();
    let mut done = 0;
    while done < steps {
        let len = chunk.max(1).min(steps - done);
        for (w, wall) in worlds.iter_mut().zip(&mut wall_s) {
            let t = Instant::now();
            w.run(len)?;
            *wall += t.elapsed().as_secs_f64();
        }
        done += len;
    }
    let steal = steal_pct(cpu_before, cpu_times());
    let per_step_us = |seconds: f64| seconds * 1e6 / steps.max(1) as f64;
    let busy_us = |d: std::time::Duration| per_step_us(d.as_secs_f64());
    let (one, many) = (worlds[0].counters().team, worlds[1].counters().team);
    let busy = busy_us(many.leader_busy) + busy_us(many.helpers_busy);
    let rate = |wall: f64| n as f64 * steps as f64 / wall;
    Ok(ScalingRow {
        n,
        threads,
        steps,
        one_thread_sphere_steps_per_s: rate(wall_s[0]),
        sphere_steps_per_s: rate(wall_s[1]),
        one_thread_step_us: per_step_us(wall_s[0]),
        step_us: per_step_us(wall_s[1]),
        one_thread_busy_us: busy_us(one.leader_busy),
        leader_busy_us: busy_us(many.leader_busy),
        helpers_busy_us: busy_us(many.helpers_busy),
        work_inflation: busy / busy_us(one.leader_busy).max(f64::MIN_POSITIVE),
        waiting_fraction: 1.0
            - busy / (threads as f64 * busy_us(many.in_passes)).max(f64::MIN_POSITIVE),
        steal_pct: steal,
    })
}

/// A steal figure for a table: one decimal, or "-" where unknown.
fn steal_cell(steal_pct: Option<f64>) -> String {
    steal_pct.map_or("-".into(), |p| format!("{p:.1}"))
}

/// Formats rows as the scaling table.
pub fn scaling_table(rows: &[ScalingRow]) -> String {
    let mut s = String::from(
        "     n  threads  steps  1-thread/s   N-thread/s  speedup  step_us (1/N)  \
         busy_us (1 | leader+helpers)  inflation  waiting%  steal%\n",
    );
    for r in rows {
        s += &format!(
            "{:>6}  {:>7}  {:>5}  {:>10.4e}  {:>11.4e}  {:>7.2}  {:>6.1}/{:<6.1}  \
             {:>7.1} | {:>6.1}+{:<6.1}      {:>9.3}  {:>8.1}  {}\n",
            r.n,
            r.threads,
            r.steps,
            r.one_thread_sphere_steps_per_s,
            r.sphere_steps_per_s,
            r.sphere_steps_per_s / r.one_thread_sphere_steps_per_s,
            r.one_thread_step_us,
            r.step_us,
            r.one_thread_busy_us,
            r.leader_busy_us,
            r.helpers_busy_us,
            r.work_inflation,
            100.0 * r.waiting_fraction,
            steal_cell(r.steal_pct)
        );
    }
    s
}

/// Formats rows as the benchmark table.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "     n  threads  steps   wall_s  sphere-steps/s  contacts/sphere  peak_MiB  B/sphere  \
         stages% (integ/neigh/contact/gather)  steal%\n",
    );
    for r in rows {
        s += &format!(
            "{:>6}  {:>7}  {:>5}  {:>7.3}  {:>14.4e}  {:>15.3}  {:>8.1}  {:>8.0}  {:<36}  {}\n",
            r.n,
            r.threads,
            r.steps,
            r.wall_s,
            r.sphere_steps_per_s,
            r.contacts_per_sphere,
            r.peak_memory_bytes as f64 / (1 << 20) as f64,
            r.world_bytes_per_sphere,
            r.stage_fractions
                .iter()
                .map(|x| format!("{:.0}", 100.0 * x))
                .collect::<Vec<_>>()
                .join("/"),
            steal_cell(r.steal_pct)
        );
    }
    if let Some(r) = rows.first() {
        s += &format!(
            "contact law: {} (every variant gives the same results)\n",
            r.law_variant
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counters come from the right fields of a real `/proc/stat` first line (kernel
    /// 6.x layout, ten fields), and a line without them gives none.
    #[test]
    fn cpu_times_read_steal_and_total() {
        let stat = "cpu  2321071 16661 120639 993511 7746 0 1359 64611 0 0\n\
                    cpu0 1152436 9124 58591 577220 1764 0 131 33940 0 0\n";
        let total = 2321071 + 16661 + 120639 + 993511 + 7746 + 1359 + 64611;
        assert_eq!(parse_cpu_times(stat), Some((64611, total)));
        assert_eq!(parse_cpu_times("cpu0 1 2 3 4 5 6 7 8\n"), None);
        assert_eq!(parse_cpu_times("cpu  1 2 3 4 5 6 7\n"), None);
        assert_eq!(parse_cpu_times("cpu  1 2 x 4 5 6 7 8\n"), None);
        assert_eq!(parse_cpu_times(""), None);
    }

    /// Steal is the change in steal over the change in all ticks; no elapsed ticks, a
    /// counter that went backwards, or a missing reading give none.
    #[test]
    fn steal_share_between_readings() {
        assert_eq!(steal_pct(Some((10, 1000)), Some((25, 1200))), Some(7.5));
        assert_eq!(steal_pct(Some((10, 1000)), Some((10, 1000))), None);
        assert_eq!(steal_pct(Some((10, 1000)), Some((5, 1200))), None);
        assert_eq!(steal_pct(None, Some((5, 1200))), None);
    }

    /// A case's JSON object carries the keys the benchmark promises (`n`, `threads`, `steps`,
    /// `wall_s`, `sphere_steps_per_s`, `contacts_per_sphere`), consistent with each other,
    /// and names the contact law's variant that ran; the table names it too.
    #[test]
    fn bench_row_json_has_the_promised_keys() {
        let r = run_case(2000, 1, 2, 10).unwrap();
        let v = serde_json::to_value(&r).unwrap();
        assert_eq!(v["n"], 2000);
        assert_eq!(v["threads"], 1);
        assert_eq!(v["steps"], 10);
        let (wall_s, rate) = (
            v["wall_s"].as_f64().unwrap(),
            v["sphere_steps_per_s"].as_f64().unwrap(),
        );
        assert!(
            wall_s > 0.0 && (rate * wall_s / 20_000.0 - 1.0).abs() < 1e-9,
            "{v}"
        );
        assert!(v["contacts_per_sphere"].as_f64().unwrap() >= 0.0, "{v}");
        assert_eq!(v["law_variant"], crate::dem::forces::law_variant());
        let t = table(&[r]);
        assert!(
            t.contains(&format!(
                "contact law: {}",
                crate::dem::forces::law_variant()
            )),
            "{t}"
        );
    }

    /// The scaling case accounts for its time: on one thread the blocks' busy time lies
    /// inside the step's wall time, the parallel world's threads are busy no longer than its
    /// wall time each, and its waiting share is a fraction (no bound that timing could break:
    /// under load a helper may get no block at all).
    #[test]
    fn scaling_case_accounts_for_its_time() {
        let r = scaling_case(2000, 2, 5, 40, 10).unwrap();
        assert_eq!((r.n, r.threads, r.steps), (2000, 2, 40));
        assert!(r.one_thread_busy_us <= r.one_thread_step_us, "{r:?}");
        assert!(
            r.leader_busy_us <= r.step_us && r.helpers_busy_us <= r.step_us,
            "{r:?}"
        );
        assert!((0.0..1.0).contains(&r.waiting_fraction), "{r:?}");
        assert!(
            r.work_inflation > 0.0 && r.sphere_steps_per_s > 0.0,
            "{r:?}"
        );
    }
}
