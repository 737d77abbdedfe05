//! CommonRoad XML.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let p = soe_fuzz::put("scenario.xml", data);
    let _ = soe_import::import_commonroad(&p);
});
