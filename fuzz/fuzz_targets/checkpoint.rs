//! Checkpoint loader: the first byte picks what is fuzzed, the rest is its content: even, the
//! model.bpk (with a valid meta.json of a small PlanTf); odd, the meta.json (with that model).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static FIXED: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    // The loader turns a panic inside a dependency's decoder into an error (catch_unwind);
    // libFuzzer's hook would abort on it anyway. Silence the hook once: a panic that escapes
    // the loader still aborts (libfuzzer-sys aborts on unwinding out of this closure).
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    let Some((&which, rest)) = data.split_first() else { return };
    let (meta, model) = FIXED.get_or_init(|| {
        // Written by the `write_fuzz_seeds` test (docs/hardening.md).
        let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/seeds/checkpoint"));
        assert!(dir.join("model.bpk").is_file(), "run write_fuzz_seeds first (docs/hardening.md)");
        (std::fs::read(dir.join("meta.json")).unwrap_or_default(), std::fs::read(dir.join("model.bpk")).unwrap_or_default())
    });
    let dir = soe_fuzz::scratch().join("ck");
    let _ = std::fs::create_dir_all(&dir);
    let (m, b) = if which % 2 == 0 { (meta.as_slice(), rest) } else { (rest, model.as_slice()) };
    let _ = std::fs::write(dir.join("meta.json"), m);
    let _ = std::fs::write(dir.join("model.bpk"), b);
    let _ = soe_models::planner::LearnedPlanner::load(&dir, "fuzz");
});
