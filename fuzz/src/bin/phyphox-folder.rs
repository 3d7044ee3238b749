//! Fuzz target `phyphox-folder` (see fuzz/src/targets.rs), run by `just fuzz`.
fn main() {
    let h = aigd_fuzz::harness("phyphox-folder");
    afl::fuzz_nohook!(|data: &[u8]| {
        h.run(data);
    });
}
