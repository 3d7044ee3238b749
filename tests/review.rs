//! `aigd review`: a sheet per turn event and an offline index page with copy-ready relabel rows.

mod common;

use common::*;
use std::path::PathBuf;

/// A synthetic session with video, ingested and reviewed: (temp dir, work dir, review dir).
fn reviewed(seed: u64) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let sd = synth(d.path(), seed, &["--duration", "40", "--video"]);
    let work = d.path().join("work");
    ok(&["ingest", sd.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    let review = d.path().join("review");
    ok(&[
        "review",
        work.to_str().unwrap(),
        "-o",
        review.to_str().unwrap(),
    ]);
    (d, work, review)
}

#[test]
fn sheets_and_index_for_every_turn() {
    let (d, work, review) = reviewed(700);
    let events: serde_json::Value =
        serde_json::from_str(&ok(&["turns", work.to_str().unwrap(), "--json"])).unwrap();
    let events = events.as_array().unwrap();
    assert!(events.len() >= 3);
    let html = std::fs::read_to_string(review.join("index.html")).unwrap();
    let mut rows = String::from("session_id,turn_id,t_start,t_end,labels,annotator,note\n");
    for e in events {
        let id = e["turn_id"].as_str().unwrap();
        assert!(
            html.contains(&format!("<img src=\"{id}.png\"")),
            "{id} not on the page"
        );
        let row = format!("synth-700,{id},,,{},,", e["direction"].as_str().unwrap());
        assert!(
            html.contains(&format!("<code>{row}</code>")),
            "no relabel row for {id}"
        );
        rows.push_str(&row);
        rows.push('\n');
        let img = image::open(review.join(format!("{id}.png")))
            .unwrap()
            .into_luma8();
        // Frames from 2 s (4 frames) before onset to the end, 8 to a row of 128 px tiles.
        let n = (e["last_frame"].as_u64().unwrap() - e["first_frame"].as_u64().unwrap() + 1 + 4)
            .min(8) as u32;
        assert_eq!(img.width(), n * 128, "{id}");
        // The pictures are the test pattern: both bright and dark cells appear.
        let bright = img.pixels().filter(|p| p.0[0] > 190).count();
        let dark = img.pixels().filter(|p| p.0[0] < 60).count();
        assert!(bright > 1000 && dark > 1000, "{id}: a blank sheet");
    }
    // The rows copied from the page form a valid relabel file that applies cleanly.
    let file = d.path().join("copied.csv");
    std::fs::write(&file, rows).unwrap();
    ok(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
        "--dry-run",
    ]);
    // Existing output needs --force.
    assert_eq!(
        run(&[
            "review",
            work.to_str().unwrap(),
            "-o",
            review.to_str().unwrap()
        ])
        .status
        .code(),
        Some(1)
    );
    ok(&[
        "review",
        work.to_str().unwrap(),
        "-o",
        review.to_str().unwrap(),
        "--force",
    ]);
}

#[test]
fn review_page_renders_in_headless_chromium() {
    let (d, _work, review) = reviewed(701);
    let shot = d.path().join("shot.png");
    let o = std::process::Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1000,1400",
        ])
        .arg(format!(
            "--user-data-dir={}",
            d.path().join("chromium").display()
        ))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", review.join("index.html").display()))
        .output()
        .expect("chromium is installed by ./dev");
    assert!(shot.is_file(), "no screenshot: {}", stderr(&o));
    let img = image::open(&shot).unwrap().into_luma8();
    let n = (img.width() * img.height()) as usize;
    let page = img.pixels().filter(|p| p.0[0] > 240).count();
    let sheets = img.pixels().filter(|p| p.0[0] < 40).count();
    // A light page with dark sheets on it: the images loaded and are shown.
    assert!(
        page * 4 > n && sheets * 10 > n,
        "page {page}, sheets {sheets} of {n} pixels"
    );
}
