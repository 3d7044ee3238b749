//! Fuzz target `sensorlogger-mp4` (see fuzz/src/targets.rs), run by `just fuzz`.
fn main() {
    let h = aigd_fuzz::harness("sensorlogger-mp4");
    afl::fuzz_nohook!(|data: &[u8]| {
        h.run(data);
    });
}
