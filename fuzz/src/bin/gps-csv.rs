//! Fuzz target `gps-csv` (see fuzz/src/targets.rs), run by `just fuzz`.
fn main() {
    let h = aigd_fuzz::harness("gps-csv");
    afl::fuzz_nohook!(|data: &[u8]| {
        h.run(data);
    });
}
