//! AV2 motion-forecasting parquet (fuzzed) with the fixture's log map.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static MAP: OnceLock<std::path::PathBuf> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    // The loader turns a panic inside a dependency's decoder into an error (catch_unwind);
    // libFuzzer's hook would abort on it anyway. Silence the hook once: a panic that escapes
    // the loader still aborts (libfuzzer-sys aborts on unwinding out of this closure).
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    let map = MAP.get_or_init(|| soe_fuzz::put("map.json", soe_e2e::fixtures::AV2_MAP_JSON.as_bytes()));
    let pq = soe_fuzz::put("scenario.parquet", data);
    let _ = soe_import::import_av2_motion(&pq, map);
});
