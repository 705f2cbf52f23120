use restube::fem::mini;
use restube::fem::simplex::CellGeometry;
fn main() {
    let p = [[1.0, 0.1], [1.3, 0.2], [1.1, 0.5]];
    let geo = CellGeometry::new(&p);
    let m = mini::MiniMoments { a: [1.3, 0.2, 0.9], a_b: [0.3, -0.2], beta: 2.0, psi: 0.7, psi_b: [0.1, 0.25] };
    let ue: [f64; 11] = std::array::from_fn(|i| 0.1 * ((i * 7 % 5) as f64 - 2.0) + 0.03 * i as f64);
    let mut k = [0.0; 121];
    mini::tangent(&geo, &m, &ue, &mut k);
    for j in 0..11 {
        let (mut up, mut um) = (ue, ue);
        up[j] += 1e-6;
        um[j] -= 1e-6;
        let (mut rp, mut rm) = ([0.0; 11], [0.0; 11]);
        mini::residual(&geo, &m, &up, &mut rp);
        mini::residual(&geo, &m, &um, &mut rm);
        for i in 0..11 {
            let fd = (rp[i] - rm[i]) / 2e-6;
            if (fd - k[i * 11 + j]).abs() > 1e-6 {
                println!("({i},{j}) K = {:.6} FD = {:.6}", k[i * 11 + j], fd);
            }
        }
    }
}
