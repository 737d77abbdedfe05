//! Generates a profile into a folder and prints the manifest summary, or with a split name
//! generates only that split in memory (development aid; `cargo xtask gen` is the tool).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use soe_synth::{Split, SynthConfig, generate, generate_split};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let profile = args.get(1).map_or("tiny", |s| s.as_str());
    let out = std::path::PathBuf::from(args.get(2).map_or("/tmp/soe-synth-gen", |s| s.as_str()));
    let cfg = SynthConfig::profile(profile).unwrap();
    let t = Instant::now();
    if let Some(split) = args.get(3).and_then(|s| Split::from_name(s)) {
        match generate_split(&cfg, split) {
            Ok(s) => println!(
                "{profile}/{}: {} scenarios in {:.2} s",
                split.name(),
                s.len(),
                t.elapsed().as_secs_f64()
            ),
            Err(e) => println!(
                "{profile}/{}: FAILED after {:.2} s: {e}",
                split.name(),
                t.elapsed().as_secs_f64()
            ),
        }
        return;
    }
    match generate(&cfg, &out) {
        Ok(m) => println!(
            "{profile}: {} scenarios, {:.1} MB, hash {}, {:.2} s",
            m.files.len(),
            m.bytes as f64 / 1e6,
            m.content_hash,
            t.elapsed().as_secs_f64()
        ),
        Err(e) => println!("{profile}: FAILED after {:.2} s: {e}", t.elapsed().as_secs_f64()),
    }
}
