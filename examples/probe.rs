use restube::model::*;
use restube::stability::*;
fn main() {
    let s = ThresholdSettings::default();
    let sc = ThresholdSettings { method: Method::Compound, ..s };
    let t0 = std::time::Instant::now();
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for pot in Potential::builtins() { for sign in Sign::both() { for faces in [Faces::Free, Faces::Clamped] {
        for ratio in [1.05, 1.25, 2.0, 5.0, 10.0, 20.0] { for m in [2u32, 8, 40, 100] {
            let p = StabilityProblem::new(pot.clone(), Tube::with_ratio(ratio).unwrap(), sign, faces, m).unwrap();
            let a = match critical_amplitude(&p, &s) { Ok(a) => a, Err(e) => { println!("ERR {} {} {} {} {} {e}", pot.name(), sign.name(), faces.name(), ratio, m); continue; } };
            let b = match critical_amplitude(&p, &sc) { Ok(a) => a, Err(e) => { println!("ERRC {} {} {} {} {} {e}", pot.name(), sign.name(), faces.name(), ratio, m); continue; } };
            n += 1;
            match (a, b) { (Some(a), Some(b)) => { let r = (a-b).abs()/a; if r > 1e-9 { println!("{} {} {} {} {} {a} {b} {r:e}", pot.name(), sign.name(), faces.name(), ratio, m);} worst = worst.max(r); }
              _ => println!("NONE {} {} {} {} {} {:?} {:?}", pot.name(), sign.name(), faces.name(), ratio, m, a, b) }
        }}
    }}}
    println!("{n} cases, worst {worst:e}, {:?}", t0.elapsed());
    for pot in Potential::builtins() { for sign in Sign::both() {
        let p = StabilityProblem::new(pot.clone(), Tube::with_ratio(2.0).unwrap(), sign, Faces::Free, 2).unwrap();
        let b = p.biot_amplitude().unwrap();
        let v: Vec<String> = [20u32, 50, 100, 200, 400].iter().map(|&m| format!("{:.5}", critical_amplitude(&p.with_m(m), &s).unwrap().unwrap()/b)).collect();
        println!("{} {} biot {b:.4}: {}", pot.name(), sign.name(), v.join(" "));
    }}
}
