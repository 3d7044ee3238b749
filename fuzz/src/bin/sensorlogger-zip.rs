//! Fuzz target `sensorlogger-zip` (see fuzz/src/targets.rs), run by `just fuzz`.
fn main() {
    let h = aigd_fuzz::harness("sensorlogger-zip");
    afl::fuzz_nohook!(|data: &[u8]| {
        h.run(data);
    });
}
