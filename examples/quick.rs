use restube::model::*;
use restube::stability::*;
fn main() {
    let tube = Tube::with_ratio(2.0).unwrap();
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            for faces in [Faces::Free, Faces::Clamped] {
                let p = StabilityProblem::new(pot.clone(), tube, sign, faces, 8).unwrap();
                let t0 = std::time::Instant::now();
                let s = ThresholdSettings::default();
                let scan = scan_modes(&p, 2, 40, &s).unwrap();
                let dt = t0.elapsed();
                let c = scan.critical.unwrap();
                let m8 = critical_amplitude(&p, &s).unwrap();
                let sc = ThresholdSettings { method: Method::Compound, ..s };
                let m8c = critical_amplitude(&p, &sc).unwrap();
                println!("{:12} {:11} {:7} crit m={} a={:.10} | m=8 ric {:?} comp {:?}  scan {:?}", pot.name(), sign.name(), faces.name(), c.m, c.alpha.unwrap(), m8, m8c, dt);
            }
        }
    }
}
