//! Fuzz target `session-json` (see fuzz/src/targets.rs), run by `just fuzz`.
fn main() {
    let h = aigd_fuzz::harness("session-json");
    afl::fuzz_nohook!(|data: &[u8]| {
        h.run(data);
    });
}
