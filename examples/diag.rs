use sanso::case::*;
use sanso::cpu::CpuEngine;
use sanso::engine::Engine;
fn main() {
    let path = std::path::PathBuf::from(std::env::args().nth(1).unwrap());
    let case = load_case(&path).unwrap();
    let scene = build_scene(&case, &path).unwrap();
    let mut e = CpuEngine::<f64>::new(&scene);
    e.prime().unwrap();
    let s = &e.state;
    let mut worst = (0.0, 0usize);
    for k in 0..s.pos.len() {
        let a = s.acc[k];
        let m = (a[0] * a[0] + a[1] * a[1]).sqrt();
        if m > worst.0 { worst = (m, k); }
    }
    let k = worst.1;
    println!("worst |a| {} at {:?} id {} drho {}", worst.0, s.pos[k], s.info[k][0], s.acc[k][3]);
    // acc along a vertical line x ~ 0.2
    for k in 0..s.pos.len() {
        let x = s.pos[k];
        if (x[0] - 0.205 - 0.03).abs() < 0.004 && s.info[k][1] == 1 { println!("y {:.4} a {:.4} {:.4} drho {:.4} p {:.2} rho {:.4}", x[1], s.acc[k][0], s.acc[k][1], s.acc[k][3], s.pres[k][0], s.vel[k][3]); }
    }
}
