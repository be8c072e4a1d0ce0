//! Checkpoints: a loaded world continues bit-for-bit; a damaged or foreign one is refused.

mod common;
use common::*;
use lunar_dust::dem::{DemError, World};

fn state_bits(w: &World) -> Vec<u64> {
    let b = w.bodies();
    (0..w.body_count())
        .flat_map(|i| {
            b.com[i]
                .iter()
                .chain(b.vel[i].iter())
                .chain(b.ang_mom[i].iter())
                .map(|c| c.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn a_loaded_checkpoint_continues_bit_for_bit() {
    let mut w = settling_box(600);
    w.run(25_000).unwrap();
    assert!(
        w.touching_pairs() > 50,
        "the checkpoint must carry contact history"
    );
    let dir = std::env::temp_dir().join(format!("ld_ckpt_{}", std::process::id()));
    let path = dir.join("bed.ckpt");
    w.save_checkpoint(&path, 42).unwrap();
    let mut loaded = World::load_checkpoint(&path, Some(42)).unwrap();
    assert_eq!(loaded.time_s(), w.time_s());
    assert_eq!(loaded.steps(), w.steps());
    w.run(3000).unwrap();
    loaded.run(3000).unwrap();
    assert_eq!(state_bits(&w), state_bits(&loaded));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn history_matters_so_the_continuation_test_can_fail() {
    // Dropping the tangential history (a fresh world with the same bodies) changes the
    // continuation: the bit-for-bit test above would catch a checkpoint that lost it.
    let mut w = settling_box(600);
    w.run(25_000).unwrap();
    let bytes = w.checkpoint_bytes(0).unwrap();
    let mut with_history = World::from_checkpoint_bytes(&bytes, None, "mem").unwrap();
    let mut without = World::from_checkpoint_bytes(&bytes, None, "mem").unwrap();
    without.debug_forget_contact_history();
    with_history.run(2000).unwrap();
    without.run(2000).unwrap();
    assert_ne!(state_bits(&with_history), state_bits(&without));
}

#[test]
fn damaged_truncated_and_foreign_checkpoints_are_refused() {
    let mut w = settling_box(100);
    w.run(100).unwrap();
    let good = w.checkpoint_bytes(7).unwrap();
    let refused = |bytes: &[u8], fp: Option<u64>| match World::from_checkpoint_bytes(
        bytes,
        fp,
        "test.ckpt",
    ) {
        Err(DemError::Checkpoint { path, reason }) => {
            assert_eq!(path, "test.ckpt");
            reason
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("accepted a bad checkpoint"),
    };
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    assert!(refused(&flipped, None).contains("checksum"));
    assert!(refused(&good[..good.len() - 10], None).contains("truncated"));
    assert!(refused(&good[..5], None).contains("truncated"));
    assert!(refused(b"definitely not a checkpoint, just text", None).contains("magic"));
    assert!(refused(&good, Some(8)).contains("different configuration"));
    let mut version = good.clone();
    version[8] = 99;
    assert!(refused(&version, None).contains("version"));
    assert!(World::from_checkpoint_bytes(&good, Some(7), "ok").is_ok());
    let missing = World::load_checkpoint(std::path::Path::new("/nonexistent/dir/x.ckpt"), None);
    assert!(matches!(missing, Err(DemError::Io { .. })));
}

#[test]
fn a_version_2_checkpoint_still_loads() {
    // The committed test beds were written before bonds and collision groups (format 2).
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/beds");
    let format = |p: &std::path::Path| {
        let bytes = std::fs::read(p).unwrap();
        u32::from_le_bytes(bytes[8..12].try_into().unwrap())
    };
    let mut beds: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ckpt"))
        .collect();
    beds.sort();
    let path = beds
        .into_iter()
        .find(|p| format(p) == 2)
        .expect("a committed bed in format 2");
    let mut w = lunar_dust::dem::World::load_checkpoint(&path, None).unwrap();
    assert!(w.bonds().is_empty());
    assert!(w.spheres().collision_group.iter().all(|&g| g == 0));
    assert_eq!(w.spheres().collision_group.len(), w.sphere_count());
    w.run(10).unwrap();
}

/// A landing world saved with its grains asleep and loaded again lands the disc as the world
/// itself does, to the bit: the histories of the sleeping contacts survive the round trip and
/// the rebuild after it (they were dropped once, and the touchdown raised 338 grains at peak
/// against 340).
#[test]
fn a_sleeping_bed_round_trips_through_a_checkpoint_to_the_same_touchdown() {
    use lunar_dust::config::LandingConfig;
    use lunar_dust::predict::{Overrides, Predictor};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/small_bed.yaml");
    let predictor = Predictor::new(
        LandingConfig::load(std::path::Path::new(path)).unwrap(),
        &mut |_| {},
    )
    .unwrap();
    let o = Overrides::default();
    let td = vertical_2mps();
    let direct = predictor.predict(&td, &o, &mut |_| {}).unwrap();
    let fp = predictor.bed().fingerprint;
    let bytes = predictor
        .bed_world(&o)
        .unwrap()
        .checkpoint_bytes(fp)
        .unwrap();
    let world = World::from_checkpoint_bytes(&bytes, Some(fp), "round trip").unwrap();
    let again = predictor
        .predict_on(
            world,
            &td,
            &o,
            &mut |_| {},
            None,
            std::time::Instant::now(),
            f64::INFINITY,
        )
        .unwrap();
    assert_eq!(again.levitated_count, direct.levitated_count);
    assert_eq!(again.max_height_series_m, direct.max_height_series_m);
    assert_eq!(again.lander_penetration_m, direct.lander_penetration_m);
}
