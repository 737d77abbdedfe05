//! Generates scenarios family by family and reports outcomes and timings (development aid).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use soe_scenario::ScenarioType;
use soe_synth::families::{FamilyParams, generate_family};
use soe_synth::generate::scenario_rng;
use soe_synth::{Split, SynthConfig};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(2, |a| a.parse().unwrap());
    let only: Option<&str> = args.get(2).map(|s| s.as_str());
    let attempts: u32 = args.get(3).map_or(1, |a| a.parse().unwrap());
    let out = std::env::var("PROBE_OUT").ok();
    let cfg = SynthConfig::profile("tiny").unwrap();
    for f in ScenarioType::CHALLENGE {
        if only.is_some_and(|o| !f.name().contains(o)) {
            continue;
        }
        let first: usize =
            std::env::var("PROBE_FROM").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
        for i in first..n {
            let t = Instant::now();
            let split = std::env::var("PROBE_SPLIT")
                .ok()
                .and_then(|s| Split::from_name(&s))
                .unwrap_or(Split::Val);
            let p = FamilyParams { shift: cfg.shift_of(split), max_attempts: attempts };
            let mut rng = scenario_rng(cfg.seed, split, f, i);
            match generate_family(f, &mut rng, &p) {
                Ok(s) => {
                    println!(
                        "OK   {:55} {i} {:6.2}s agents {:3} bytes {}",
                        f.name(),
                        t.elapsed().as_secs_f64(),
                        s.agents.len(),
                        soe_scenario::io::to_ron_string(&s).unwrap().len()
                    );
                    if let Some(dir) = &out {
                        let mut s = s;
                        s.id = format!("{}-{i}", f.name());
                        let path = std::path::Path::new(dir).join(format!("{}.ron", s.id));
                        soe_scenario::io::save_scenario(&s, &path).unwrap();
                    }
                }
                Err(e) => {
                    println!("FAIL {:55} {i} {:6.2}s {e}", f.name(), t.elapsed().as_secs_f64())
                }
            }
        }
    }
}
