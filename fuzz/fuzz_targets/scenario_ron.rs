//! Scenario RON loader + validator; a scenario that passes is also indexed (the R-trees assume
//! what the validator promises).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(s) = soe_scenario::io::parse_scenario(text, std::path::Path::new("fuzz.ron")) {
        let _ = soe_scenario::MapIndex::new(&s.map);
    }
});
