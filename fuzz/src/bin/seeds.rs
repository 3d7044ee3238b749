//! `seeds OUT`: makes OUT/base (what every target reads besides its input) and OUT/in/<target>/
//! (the seed inputs), then runs each seed once through its target and says whether the
//! library accepted it. Targets without seeds (the GoPro ones without ../shared/realdata) get
//! no directory, and `just fuzz` skips them.
use aigd_fuzz::targets::{prepare, seeds, Harness, TARGETS};
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::args().nth(1).expect("usage: seeds OUT"));
    let base = out.join("base");
    if base.exists() {
        std::fs::remove_dir_all(&base).unwrap();
    }
    prepare(&base);
    let scratch = tempfile::tempdir().unwrap();
    for t in TARGETS {
        let dir = out.join("in").join(t);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        let s = seeds(t, &base);
        if s.is_empty() {
            println!("{t:20} no seeds (needs ../shared/realdata); skipped");
            continue;
        }
        std::fs::create_dir_all(&dir).unwrap();
        let h = Harness::new(t, &base, &scratch.path().join(t));
        let sizes: Vec<String> = s.iter().map(|b| format!("{} B", b.len())).collect();
        let mut verdicts = Vec::new();
        for (i, b) in s.iter().enumerate() {
            std::fs::write(dir.join(format!("seed-{i}")), b).unwrap();
            verdicts.push(match h.run(b) {
                None => "accepted".to_string(),
                Some(m) => format!("refused ({m})"),
            });
        }
        println!("{t:20} {} seeds: {}", s.len(), sizes.join(", "));
        for v in verdicts {
            println!("{:20}   {v}", "");
        }
    }
}
