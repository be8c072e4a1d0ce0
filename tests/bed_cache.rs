//! The settled bed: built once, at rest, cached under a key of everything that shapes it, and
//! rebuilt (never trusted) when the cached file is damaged.

use lunar_dust::config::LandingConfig;
use lunar_dust::scenario::bed::{self, BedProgress};

/// A tiny bed (a few hundred large grains) that builds in seconds.
fn tiny(dir: &std::path::Path) -> LandingConfig {
    let mut c = LandingConfig::from_yaml(
        "gravity_mps2: 1.68\nbed:\n  width_lander_diameters: 1.2\n  fine: { r1_min_m: 8.0e-3, r1_max_m: 9.0e-3, depth_m: 0.012 }\n  coarse: { size_ratio: 2.0, depth_m: 0.03 }\n",
        "tiny",
    )
    .unwrap();
    c.cache_dir = Some(dir.to_path_buf());
    c
}

#[test]
fn the_cache_key_follows_what_shapes_the_bed_and_nothing_else() {
    let base = LandingConfig::default();
    let k0 = bed::fingerprint(&base).unwrap();
    let mut same = base.clone();
    same.touchdown.speed_mps = 3.0;
    same.prediction.horizon_s = 0.5;
    same.numerics.threads = Some(1);
    same.numerics.sleep.enabled = false;
    same.lander.material.friction_coefficient = 0.5;
    assert_eq!(
        bed::fingerprint(&same).unwrap(),
        k0,
        "touchdown, outputs and threads do not shape the bed"
    );
    type Change = Box<dyn Fn(&mut LandingConfig)>;
    let changes: Vec<Change> = vec![
        Box::new(|c| c.gravity_mps2 = 1.68),
        Box::new(|c| c.dust.normal_stiffness_n_per_m = 2e5),
        Box::new(|c| c.dust.friction_coefficient = 0.4),
        Box::new(|c| c.bed.fine.r1_min_m *= 1.01),
        Box::new(|c| c.bed.coarse.depth_m += 0.01),
        Box::new(|c| c.bed.seed = 99),
        Box::new(|c| c.bed.fine.shapes.pop().map(|_| ()).unwrap_or(())),
        Box::new(|c| c.lander.disc_diameter_m = 0.2),
        Box::new(|c| c.numerics.time_step_s = Some(1e-6)),
    ];
    for (i, change) in changes.iter().enumerate() {
        let mut c = base.clone();
        change(&mut c);
        assert_ne!(
            bed::fingerprint(&c).unwrap(),
            k0,
            "change {i} must give a new bed"
        );
    }
}

#[test]
fn a_bed_is_built_at_rest_cached_reused_and_rebuilt_when_damaged() {
    let dir = std::env::temp_dir().join(format!("ld_bed_cache_{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let cfg = tiny(&dir);
    let mut events = Vec::new();
    let b1 = bed::load_or_build(&cfg, &mut |p| events.push(p)).unwrap();
    assert!(
        events
            .iter()
            .any(|e| matches!(e, BedProgress::Building { .. })),
        "first load builds"
    );
    assert!(events.iter().any(|e| matches!(e, BedProgress::Saved(_))));
    let last_over = events
        .iter()
        .filter_map(|e| match e {
            BedProgress::Settling {
                over_threshold,
                awake,
                ..
            } => Some((*over_threshold, *awake)),
            _ => None,
        })
        .next_back()
        .expect("settling reported");
    assert!(
        last_over.0 < 1.0 || last_over.1 == 0,
        "not at rest: {last_over:?}"
    );
    println!(
        "tiny bed: {} fine + {} coarse grains, {} spheres, surface {:.4} m, settled in {:.2} s",
        b1.fine_grains, b1.coarse_grains, b1.spheres, b1.surface_z_m, b1.settle_time_s
    );
    assert!(b1.fine_grains > 50 && b1.coarse_grains > 5);
    // The surface is above the coarse layer and below the loose stack's top.
    assert!(b1.surface_z_m > cfg.bed.coarse.depth_m * 0.5 && b1.surface_z_m < 0.2);
    // Every grain is in the trough.
    let w =
        lunar_dust::dem::World::from_checkpoint_bytes(&b1.checkpoint, Some(b1.fingerprint), "bed")
            .unwrap();
    for x in &w.bodies().com {
        assert!(x.x > 0.0 && x.x < b1.width_m && x.y > 0.0 && x.y < b1.width_m && x.z > 0.0);
    }
    // Second time: from the cache, identical.
    let mut events = Vec::new();
    let b2 = bed::load_or_build(&cfg, &mut |p| events.push(p)).unwrap();
    assert!(
        matches!(events.as_slice(), [BedProgress::Cached(_)]),
        "{events:?}"
    );
    assert_eq!(b2.checkpoint, b1.checkpoint);
    // A damaged cache file is not trusted: rebuilt, to the same bed.
    let path = bed::cached_path(&cfg).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&path, &bytes).unwrap();
    let mut events = Vec::new();
    let b3 = bed::load_or_build(&cfg, &mut |p| events.push(p)).unwrap();
    assert!(
        events
            .iter()
            .any(|e| matches!(e, BedProgress::Building { .. })),
        "damaged cache must be rebuilt"
    );
    assert_eq!(b3.checkpoint, b1.checkpoint, "the rebuild is deterministic");
    std::fs::remove_dir_all(&dir).ok();
}
