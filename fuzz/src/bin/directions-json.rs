//! Fuzz target `directions-json` (see fuzz/src/targets.rs), run by `just fuzz`.
fn main() {
    let h = aigd_fuzz::harness("directions-json");
    afl::fuzz_nohook!(|data: &[u8]| {
        h.run(data);
    });
}
