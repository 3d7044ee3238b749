//! Fuzz target `gpmf` (see fuzz/src/targets.rs), run by `just fuzz`.
fn main() {
    let h = aigd_fuzz::harness("gpmf");
    afl::fuzz_nohook!(|data: &[u8]| {
        h.run(data);
    });
}
