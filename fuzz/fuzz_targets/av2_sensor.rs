//! AV2 sensor-log annotations feather (fuzzed) with the fixture's ego poses and log map.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static FIXED: OnceLock<(std::path::PathBuf, std::path::PathBuf)> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    // The loader turns a panic inside a dependency's decoder into an error (catch_unwind);
    // libFuzzer's hook would abort on it anyway. Silence the hook once: a panic that escapes
    // the loader still aborts (libfuzzer-sys aborts on unwinding out of this closure).
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    let (poses, map) = FIXED.get_or_init(|| {
        let t = soe_e2e::fixtures::av2_poses_table();
        (
            soe_fuzz::put("poses.feather", &soe_e2e::fixtures::feather_bytes(&t).unwrap_or_default()),
            soe_fuzz::put("map.json", soe_e2e::fixtures::AV2_MAP_JSON.as_bytes()),
        )
    });
    let ann = soe_fuzz::put("annotations.feather", data);
    let _ = soe_import::import_av2_sensor(&ann, poses, map);
});
