//! AV2 log map JSON (fuzzed) with the fixture's parquet log.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static PQ: OnceLock<std::path::PathBuf> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    let pq = PQ.get_or_init(|| {
        let t = soe_e2e::fixtures::av2_motion_table();
        soe_fuzz::put("scenario.parquet", &soe_e2e::fixtures::parquet_bytes(&t).unwrap_or_default())
    });
    let map = soe_fuzz::put("map.json", data);
    let _ = soe_import::import_av2_motion(pq, &map);
});
