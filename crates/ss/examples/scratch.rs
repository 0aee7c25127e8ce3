use rotorvib_ss::synth::*;
use rotorvib_ss::*;
use std::time::Instant;
fn main() {
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let nf: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let spec = StructuralSpec { n_states: n, n_inputs: 6, n_outputs: 30, freq_range_hz: (1.0, 100.0), damping_range: (0.005, 0.03), dense: true, seed: 1 };
    let sys = structural(&spec).unwrap();
    let w: Vec<f64> = (0..nf).map(|k| 2.0*std::f64::consts::PI*0.5*(300.0f64).powf(k as f64/(nf-1) as f64)).collect();
    for path in [None, Some(FrfPath::Hessenberg)] {
        let t = Instant::now();
        let opts = match path { None => FrfOptions::auto(), Some(p) => FrfOptions::forced(p) };
        let frf = FrequencyResponse::prepare(&sys, &opts).unwrap();
        let tp = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let ww = if path.is_some() { &w[..50] } else { &w[..] };
        let g = frf.sweep(ww, Parallelism::Sequential).unwrap();
        let ts = t.elapsed().as_secs_f64();
        println!("{:?} kappa {:?} prep {:.3} sweep {:.4} ({} freq) per-freq {:.3e} {}", frf.path(), frf.report().eigvec_condition, tp, ts, ww.len(), ts/ww.len() as f64, g.get(0,0,0));
    }
}
