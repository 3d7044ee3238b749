//! The bundled fixtures are what fixtures/regenerate.sh makes, and they label as expected.

mod common;

use common::*;

#[test]
fn fixtures_match_their_regeneration_script() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let o = std::process::Command::new("bash")
        .arg(root().join("fixtures/regenerate.sh"))
        .arg(env!("CARGO_BIN_EXE_aigd"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let bundled = root().join("fixtures/sessions");
    let mut names: Vec<_> = std::fs::read_dir(&bundled)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(names.len(), 5);
    for n in &names {
        let mut files: Vec<_> = std::fs::read_dir(bundled.join(n))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        files.sort();
        let mut fresh: Vec<_> = std::fs::read_dir(out.join(n))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        fresh.sort();
        assert_eq!(
            files,
            fresh,
            "fixtures/sessions/{} holds other files than a fresh `aigd synth`",
            n.to_string_lossy()
        );
        for f in files.iter().filter(|f| *f != "clip.mp4") {
            let a = std::fs::read(bundled.join(n).join(f)).unwrap();
            let b = std::fs::read(out.join(n).join(f)).unwrap();
            assert!(
                a == b,
                "fixtures/sessions/{}/{} differs from a fresh `aigd synth`; run `just fixtures`",
                n.to_string_lossy(),
                f.to_string_lossy()
            );
        }
    }
    let total: u64 = walk_size(&bundled);
    assert!(total < 2 * 1024 * 1024, "fixtures take {total} bytes");
}

fn walk_size(p: &std::path::Path) -> u64 {
    std::fs::read_dir(p)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                walk_size(&e.path())
            } else {
                e.metadata().unwrap().len()
            }
        })
        .sum()
}

#[test]
fn fixtures_label_to_their_truth() {
    let dir = tempfile::tempdir().unwrap();
    for n in ["synth-11", "synth-12", "synth-13", "synth-14", "synth-15"] {
        let sd = root().join("fixtures/sessions").join(n);
        let out = dir.path().join(n);
        ok(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let (rows, _) = read_labels(&out.join("labels.parquet"));
        let truth = read_truth(&sd.join("truth.csv"));
        let (agree, clear) = clear_agreement(&rows, &truth);
        assert!(
            agree * 100 >= clear * 97,
            "{n}: {agree} of {clear} clear frames agree"
        );
    }
}
