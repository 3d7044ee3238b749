//! Fuzz target `relabel` (see fuzz/src/targets.rs), run by `just fuzz`.
fn main() {
    let h = aigd_fuzz::harness("relabel");
    afl::fuzz_nohook!(|data: &[u8]| {
        h.run(data);
    });
}
