//! Normal-operation peaks of the measured skew and skew rate per law on the realistic bench (no
//! fault): the margins behind the skew monitor's default limits (`gantry_core::safety`).
use gantry_cli::fault_campaign::*;
use gantry_sim::run_closed_loop;

fn main() {
    let base = base_config();
    for sp in campaign_speeds() {
        for (l, name) in LAWS.iter().enumerate() {
            let mut cfg = base;
            cfg.reference = sp.reference;
            cfg.duration_s = 4.0;
            let mut c = law(l, cfg.limits).unwrap();
            let log = run_closed_loop(&cfg, &mut c).unwrap();
            let mut ms = (0.0f64, 0.0);
            let mut mr = (0.0f64, 0.0);
            let mut mt = 0.0f64;
            for s in &log.samples {
                let sk = (s.x1_meas - s.x2_meas).abs();
                let r = (s.v1_est - s.v2_est).abs();
                if sk > ms.0 {
                    ms = (sk, s.t);
                }
                if r > mr.0 {
                    mr = (r, s.t);
                }
                if s.t > 0.5 {
                    mt = mt.max(r);
                }
            }
            println!("{:8} {:6} max meas skew {:8.1} µm at {:.3} | max skew rate {:8.2} mm/s at {:.4} | after 0.5 s {:8.2} mm/s", sp.name, name, ms.0*1e6, ms.1, mr.0*1e3, mr.1, mt*1e3);
        }
    }
}
