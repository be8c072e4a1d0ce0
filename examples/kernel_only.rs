use lunar_dust::dem::contact::{contact_force, Dashpots, NormalDashpot};
use lunar_dust::dem::material::PairParams;
use lunar_dust::dem::Vec3;
fn main() {
    let n = 200_000;
    let mut rng = 12345u64;
    let mut r = || { rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17; (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5 };
    let ns: Vec<Vec3> = (0..n).map(|_| Vec3::new(r(), r(), r()).normalize()).collect();
    let vs: Vec<Vec3> = (0..n).map(|_| Vec3::new(r(), r(), r()) * 1e-3).collect();
    let mut xis: Vec<Vec3> = (0..n).map(|_| Vec3::new(r(), r(), r()) * 1e-9).collect();
    let ov: Vec<f64> = (0..n).map(|_| (r() + 0.5) * 1e-8).collect();
    let p = PairParams { kn: 1e5, ks: 1e5, mu: 0.3, beta_n: 0.7, beta_s: 0.0 };
    let d = Dashpots { normal: 1.066, tangential: 0.0 };
    let mut best = f64::INFINITY;
    let mut acc = Vec3::zeros();
    for _ in 0..50 {
        let t = std::time::Instant::now();
        for i in 0..n {
            acc += contact_force(&ns[i], ov[i], &vs[i], &mut xis[i], &p, &d, 2e-6, NormalDashpot::Tensile);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("{:.2} ns per contact_force  {acc:?}", best / n as f64 * 1e9);
}
