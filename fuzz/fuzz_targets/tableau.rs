//! Any bytes as a tableau file: `Ok` or a one-line error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = stepwise::scheme::from_toml_str(&text, "fuzz") {
        assert!(!e.to_string().contains('\n'));
    }
});
