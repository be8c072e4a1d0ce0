fn main() {
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(50000);
    let mut w = lunar_dust::bench::settle_world(n).unwrap();
    w.set_threads(1).unwrap();
    w.run(100).unwrap();
    println!("partner distance pct 50/75/90/95/99: {:?}", w.debug_partner_distance_percentiles());
    w.reset_counters();
    let t = std::time::Instant::now();
    let steps: u64 = std::env::var("STEPS").map(|s| s.parse().unwrap()).unwrap_or(500); w.run(steps).unwrap();
    let el = t.elapsed().as_secs_f64();
    let c = w.counters();
    let per = |d: std::time::Duration| d.as_secs_f64() / steps as f64 / n as f64 * 1e9;
    println!("ns/sphere-step total {:.1} integ {:.1} neigh {:.1} contact {:.1} gather {:.1}  | per touching pair contact {:.1} ns",
        el / steps as f64 / n as f64 * 1e9, per(c.integrate), per(c.neighbor), per(c.contacts), per(c.gather),
        c.contacts.as_secs_f64() / steps as f64 / (w.touching_pairs() + w.touching_wall_pairs()) as f64 * 1e9);
}
