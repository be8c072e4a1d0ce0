fn main() {
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(50000);
    let th: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1);
    let path = std::path::PathBuf::from(format!("/tmp/kern_{n}.ckpt"));
    let mut w = if path.exists() {
        lunar_dust::dem::World::load_checkpoint(&path, None).unwrap()
    } else {
        let mut w = lunar_dust::bench::settle_world(n).unwrap();
        w.run(2200).unwrap();
        w.save_checkpoint(&path, 0).unwrap();
        w
    };
    w.set_threads(th).unwrap();
    w.run(1).unwrap();
    let c = w.debug_time_contact_pass(100);
    let b = w.debug_time_body_pass(100);
    let tp = w.touching_pairs() as f64; println!("cross entries {} of {} touching", w.debug_cross_entries(), tp);
    println!("n={n} th={th} contact {:.1} ns/sphere ({:.1} ns/touching pair, {:.2} touching/sphere, {:.2} listed/sphere)  body(gather) {:.1} ns/sphere", c / n as f64 * 1e9, c / tp * 1e9, tp / n as f64, w.listed_pairs() as f64 / n as f64, b / n as f64 * 1e9);
}
