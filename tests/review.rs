//! `aigd review`: a sheet per turn event and an offline index page with copy-ready relabel rows.

mod common;

use common::*;
use std::path::{Path, PathBuf};

/// The turns the page carries for its script.
fn page_data(html: &str) -> serde_json::Value {
    let json = html
        .split("<script type=\"application/json\" id=\"aigd-data\">")
        .nth(1)
        .and_then(|s| s.split("</script>").next())
        .expect("the page carries its turns");
    serde_json::from_str(json).unwrap()
}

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
    let data = page_data(&html);
    let listed = data["turns"].as_array().unwrap();
    assert_eq!(listed.len(), events.len(), "a turn per event, in order");
    assert_eq!(data["window_s"], 2.0);
    for (e, p) in events.iter().zip(listed) {
        let id = e["turn_id"].as_str().unwrap();
        for k in ["session_id", "turn_id", "direction", "t_start", "t_end"] {
            assert_eq!(p[k], e[k], "{id}: {k}");
        }
        assert!(
            html.contains(&format!("<img src=\"{id}.png\"")),
            "{id} not on the page"
        );
        // The turn's start in RFC 3339 (UTC), as times are shown everywhere.
        let start = aigd::time::rfc3339(e["t_start"].as_f64().unwrap());
        assert!(start.ends_with('Z') && start.contains('T'), "{start}");
        assert!(
            html.contains(&format!(" s from {start}, ")),
            "{id}: no {start}"
        );
        let img = image::open(review.join(format!("{id}.png")))
            .unwrap()
            .into_luma8();
        // Frames from 2 s (4 frames) before onset to the end, 8 to a row of 128 px tiles.
        let n = (e["last_frame"].as_u64().unwrap() - e["first_frame"].as_u64().unwrap() + 1 + 4)
            .min(8) as u32;
        assert_eq!(img.width(), n * 128, "{id}");
        assert_eq!(
            (p["width"].as_u64(), p["height"].as_u64()),
            (Some(img.width() as u64), Some(img.height() as u64)),
            "{id}: the page's geometry is the sheet's"
        );
        // The pictures are the test pattern: both bright and dark cells appear.
        let bright = img.pixels().filter(|p| p.0[0] > 190).count();
        let dark = img.pixels().filter(|p| p.0[0] < 60).count();
        assert!(bright > 1000 && dark > 1000, "{id}: a blank sheet");
    }
    // Nothing on the page comes from elsewhere: no URL, no external script, style or font.
    for bad in [
        "http:",
        "https:",
        "src=\"//",
        "href=",
        "<link",
        "<script src",
        "@import",
        "@font-face",
        "url(",
    ] {
        assert!(!html.contains(bad), "{bad} in the page");
    }
    // The same inputs give the same bytes.
    let again = d.path().join("again");
    ok(&[
        "review",
        work.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]);
    let files = |dir: &Path| {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let p = e.unwrap().path();
                (
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    };
    assert!(
        files(&review) == files(&again),
        "a rerun changed the review"
    );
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
fn review_io_errors_name_the_path() {
    let (d, work, _review) = reviewed(702);
    // The output's parent is a file: creating the directory fails.
    let blocker = d.path().join("blocker");
    std::fs::write(&blocker, b"").unwrap();
    let o = run(&[
        "review",
        work.to_str().unwrap(),
        "-o",
        blocker.join("review").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(&format!("{}: ", blocker.display())),
        "{}",
        stderr(&o)
    );
    // Writing a sheet fails: a 1 KiB file-size limit (SIGXFSZ ignored, so writes fail with
    // EFBIG) stops the first PNG.
    let out = d.path().join("small").join("review");
    let o = std::process::Command::new("bash")
        .args([
            "-c",
            "trap '' XFSZ; ulimit -f 1; exec \"$0\" \"$@\"",
            env!("CARGO_BIN_EXE_aigd"),
            "review",
            work.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(".png: ") && err.contains("synth-702-f"),
        "{err}"
    );
    // Nothing is left: no output, no temporary directory.
    assert_eq!(std::fs::read_dir(out.parent().unwrap()).unwrap().count(), 0);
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

/// labels.parquet of one session through the independent readers, as columns.
fn labels_of(work: &Path, session: &str) -> serde_json::Value {
    let o = reader(
        "check_table.py",
        &[
            &work.join(session).join("labels.parquet"),
            &root().join("schemas/labels.parquet.json"),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["columns"].clone()
}

/// Where the browser test leaves its screenshots: kept after the run, never committed.
fn artefacts() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("review-page");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// An annotator in Chromium (tests/readers/review_page.py drives it): keys set LEFT|RIGHT on
/// two turns, the downloaded file is byte for byte the relabel format and `aigd relabel`
/// applies it; a reload keeps the work, loading the file back shows it, rows the page cannot
/// show survive, and the page asks the network for nothing.
#[test]
fn annotator_labels_with_keys_and_the_download_relabels() {
    let (d, work, review) = reviewed(702);
    let turns: serde_json::Value =
        serde_json::from_str(&ok(&["turns", work.to_str().unwrap(), "--json"])).unwrap();
    let turns = turns.as_array().unwrap();
    assert!(turns.len() >= 4, "the fixture needs four turns");
    let id = |i: usize| turns[i]["turn_id"].as_str().unwrap().to_string();
    let dir = |i: usize| turns[i]["direction"].as_str().unwrap().to_string();
    let sid = "synth-702";
    // The name and the note hold keys the page acts on outside the fields (j, k, 2, ?), and
    // the note needs quoting.
    let (annotator, note) = ("anja k2", r#"T junction 2, "wide" right?"#);
    let extra = format!(
        "synth-9999,synth-9999-f3,,,LEFT|RIGHT,bob,not on this page\n\
         {sid},,1700000001.0,1700000002.0,FRONT|LEFT,bob,\"a range, kept\"\n"
    );
    let shots = artefacts();
    let (zoom_png, page_png) = (shots.join("zoom.png"), shots.join("page.png"));
    let plan = d.path().join("plan.json");
    std::fs::write(
        &plan,
        serde_json::json!({
            "turns": turns.iter().map(|t| serde_json::json!({
                "turn_id": t["turn_id"], "direction": t["direction"]})).collect::<Vec<_>>(),
            "annotator": annotator,
            "note": note,
            "extra_rows": extra,
            "screenshot": zoom_png,
            "page_screenshot": page_png,
        })
        .to_string(),
    )
    .unwrap();
    let o = reader(
        "review_page.py",
        &[&review.join("index.html"), d.path(), &plan],
    );
    assert!(
        o.status.success(),
        "the browser run failed (./dev installs chromium-driver and selenium): {}",
        stderr(&o)
    );
    let seen: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    eprintln!(
        "review page screenshots: {} and {}",
        zoom_png.display(),
        page_png.display()
    );

    // Every turn starts at its automatic label, not reviewed.
    let n = turns.len();
    let pressed = |snap: &serde_json::Value, i: usize| -> String {
        let p = &snap["turns"][i]["pressed"];
        ["LEFT", "RIGHT", "FRONT"]
            .iter()
            .enumerate()
            .filter(|(k, _)| p[k] == true)
            .map(|(_, name)| *name)
            .collect::<Vec<_>>()
            .join("|")
    };
    let initial = &seen["initial"];
    assert_eq!(initial["progress"], format!("0 / {n} reviewed, 0 changed"));
    for i in 0..n {
        assert_eq!(pressed(initial, i), dir(i), "turn {i} preset");
        assert_eq!(initial["turns"][i]["reviewed"], false);
    }
    // Typing the name moved nothing and toggled nothing.
    assert_eq!(seen["after_name"]["annotator"], annotator);
    assert_eq!(seen["after_name"]["turns"], initial["turns"]);
    assert_eq!(seen["note_field_focused"], true, "n focuses the note");

    // The refused row was flagged on the page and in the dialog, with the reason.
    let c_only = if dir(3) == "LEFT" { "RIGHT" } else { "LEFT" };
    let refused = &seen["refused"]["turns"][3];
    assert_eq!(refused["refused"], true, "{refused}");
    assert!(
        refused["status"]
            .as_str()
            .unwrap()
            .contains(&format!("{c_only} drops {}", dir(3))),
        "{refused}"
    );
    let dialog = seen["refusal_dialog"].as_str().unwrap();
    assert!(
        dialog.contains(&id(3)) && dialog.contains("--allow-drop"),
        "{dialog}"
    );
    assert_eq!(seen["refusal_with_shown"], true);
    assert_eq!(seen["help_open"], true, "? shows the keys");

    // Turn 2 was only passed over; turn 4 was confirmed at its own label.
    let before = &seen["before_download"];
    assert_eq!(before["progress"], format!("3 / {n} reviewed, 2 changed"));
    let reviewed_flags: Vec<bool> = (0..n)
        .map(|i| before["turns"][i]["reviewed"].as_bool().unwrap())
        .collect();
    let mut want = vec![false; n];
    want[0] = true;
    want[2] = true;
    want[3] = true;
    assert_eq!(reviewed_flags, want);
    assert_eq!(
        before["turns"][1]["current"], true,
        "k k went back to turn 2"
    );

    // The files, byte for byte.
    let header = "session_id,turn_id,t_start,t_end,labels,annotator,note\n";
    let changed = format!(
        "{header}{sid},{},,,LEFT|RIGHT,{annotator},\n{sid},{},,,LEFT|RIGHT,{annotator},\"T junction 2, \"\"wide\"\" right?\"\n",
        id(0),
        id(2)
    );
    assert_eq!(seen["changed_csv"], changed.as_str());
    let all = format!("{changed}{sid},{},,,{},{annotator},\n", id(3), dir(3));
    assert_eq!(seen["all_csv"], all.as_str());

    // A reload keeps the work, the name and the choice of rows.
    let reload = &seen["after_reload"];
    assert_eq!(reload["progress"], before["progress"]);
    assert_eq!(reload["annotator"], annotator);
    assert_eq!(reload["mode"], "all");
    for i in 0..n {
        for k in ["pressed", "reviewed", "changed", "note"] {
            assert_eq!(
                reload["turns"][i][k], before["turns"][i][k],
                "turn {i} {k} after reload"
            );
        }
    }

    // The enlarged sheet: every frame of the sheet at 4×, the onset and the row's frames marked.
    let zoom = &seen["zoom"];
    assert_eq!(zoom["turn_id"], id(0).as_str());
    let (first, last) = (
        turns[0]["first_frame"].as_u64().unwrap(),
        turns[0]["last_frame"].as_u64().unwrap(),
    );
    let shown: Vec<u64> = (first - 4..=last).collect();
    assert_eq!(zoom["frames"], serde_json::json!(shown));
    assert_eq!(zoom["onset"], serde_json::json!([first]));
    let px: Vec<f64> = (0..2)
        .map(|k| zoom["picture_px"][k].as_f64().unwrap())
        .collect();
    assert_eq!(px, [512.0, 512.0], "frames at 4× of 128 px");
    assert_eq!(zoom["onset_in_view"], true);
    assert_eq!(seen["zoom_closed"], true);
    let shot = image::open(&zoom_png).unwrap().into_rgb8();
    let amber = shot
        .pixels()
        .filter(|p| p.0[0] > 220 && (150..215).contains(&p.0[1]) && p.0[2] < 60)
        .count();
    assert!(
        amber > 4000,
        "the onset outline is not in the screenshot ({amber} px)"
    );

    // A second annotator: nothing in the browser, then the first file loaded.
    let cleared = &seen["cleared"];
    assert_eq!(cleared["progress"], format!("0 / {n} reviewed, 0 changed"));
    let loaded = &seen["after_import"];
    assert_eq!(loaded["progress"], format!("2 / {n} reviewed, 2 changed"));
    for i in 0..n {
        let want = if i == 0 || i == 2 {
            "LEFT|RIGHT".to_string()
        } else {
            dir(i)
        };
        assert_eq!(pressed(loaded, i), want, "turn {i} after loading the file");
        assert_eq!(loaded["turns"][i]["reviewed"], i == 0 || i == 2);
    }
    assert_eq!(loaded["turns"][2]["note"], note);
    let message = loaded["message"].as_str().unwrap();
    assert!(
        message.contains("2 rows shown") && message.contains("2 kept"),
        "{message}"
    );
    // Rows the page cannot show are written back as they were, after the page's rows.
    assert_eq!(seen["reexport_csv"], format!("{changed}{extra}").as_str());

    // Only file: URLs (and none at all of the network), and a request would have been seen.
    assert_eq!(seen["requests"], serde_json::json!([]));
    assert_eq!(seen["probe_seen"], true);
    assert_eq!(seen["console_errors"], serde_json::json!([]));

    // aigd relabel takes the downloaded file as it is.
    let file = d.path().join("relabels.csv");
    std::fs::write(&file, seen["changed_csv"].as_str().unwrap()).unwrap();
    ok(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
    ]);
    // The frames of the first 2 s of turns 1 and 3 (or the whole turn, when shorter) are
    // LEFT|RIGHT, and no other frame changed.
    let covered = |i: usize, t: f64| {
        let a = turns[i]["t_start"].as_f64().unwrap();
        let b = (a + 2.0).min(turns[i]["t_end"].as_f64().unwrap());
        t >= a - 1e-6 && t < b - 1e-6
    };
    let c = labels_of(&work, sid);
    let frames = c["frame_index"].as_array().unwrap().len();
    let mut multi = Vec::new();
    for i in 0..frames {
        let on = |k: &str| c[k][i].as_bool().unwrap();
        let t = c["t"][i].as_f64().unwrap();
        let k = c["frame_index"][i].as_u64().unwrap();
        let mine = covered(0, t) || covered(2, t);
        assert_eq!(c["label_source"][i] == "relabel", mine, "frame {k}");
        if mine {
            assert!(on("left") && on("right") && !on("front"), "frame {k}");
            multi.push(k);
        } else {
            for l in ["left", "right", "front"] {
                assert_eq!(on(l), on(&format!("auto_{l}")), "frame {k} {l}");
            }
        }
    }
    assert!(multi.len() >= 4, "{multi:?}");
    // The page outlined exactly these frames.
    let page = page_data(&std::fs::read_to_string(review.join("index.html")).unwrap());
    let outlined: Vec<u64> = [0, 2]
        .iter()
        .flat_map(|&i| {
            page["turns"][i]["frames"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|f| f["covered"] == true)
                .map(|f| f["frame_index"].as_u64().unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(outlined, multi);
    assert_eq!(
        zoom["covered"],
        serde_json::json!(multi.iter().filter(|&&k| k <= last).collect::<Vec<_>>())
    );
    // The all-reviewed file applies too, and leaves turn 4 at its own direction.
    std::fs::write(&file, seen["all_csv"].as_str().unwrap()).unwrap();
    ok(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
    ]);
    let after = labels_of(&work, sid);
    for k in ["left", "right", "front"] {
        assert_eq!(after[k], c[k], "{k}: turn 4 was added at its own label");
    }
}

/// The issue's bar: 40 turns and more reviewed with the keyboard alone (Tab to the name, a key
/// to add a direction, Enter to confirm, d to download), and the file relabels them.
#[test]
fn forty_turns_with_the_keyboard_alone() {
    let d = tempfile::tempdir().unwrap();
    let sd = synth(d.path(), 704, &["--duration", "400"]);
    let work = d.path().join("work");
    ok(&["ingest", sd.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    let review = d.path().join("review");
    ok(&[
        "review",
        work.to_str().unwrap(),
        "-o",
        review.to_str().unwrap(),
    ]);
    let turns: serde_json::Value =
        serde_json::from_str(&ok(&["turns", work.to_str().unwrap(), "--json"])).unwrap();
    let turns = turns.as_array().unwrap();
    let n = turns.len();
    assert!(n >= 40, "{n} turns");
    let plan = d.path().join("plan.json");
    std::fs::write(
        &plan,
        serde_json::json!({
            "scenario": "keyboard",
            "turns": turns.iter().map(|t| serde_json::json!({
                "turn_id": t["turn_id"], "direction": t["direction"]})).collect::<Vec<_>>(),
            "annotator": "kim",
            "change_every": 3,
        })
        .to_string(),
    )
    .unwrap();
    let o = reader(
        "review_page.py",
        &[&review.join("index.html"), d.path(), &plan],
    );
    assert!(o.status.success(), "the browser run failed: {}", stderr(&o));
    let seen: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(seen["name_focused"], true, "Tab reaches the name first");
    let changed: Vec<usize> = (0..n).step_by(3).collect();
    assert_eq!(
        seen["done"]["progress"],
        format!("{n} / {n} reviewed, {} changed", changed.len())
    );
    let mut want = String::from("session_id,turn_id,t_start,t_end,labels,annotator,note\n");
    for &i in &changed {
        want.push_str(&format!(
            "synth-704,{},,,LEFT|RIGHT,kim,\n",
            turns[i]["turn_id"].as_str().unwrap()
        ));
    }
    assert_eq!(seen["csv"], want.as_str());
    assert_eq!(seen["requests"], serde_json::json!([]));
    assert_eq!(seen["console_errors"], serde_json::json!([]));
    let file = d.path().join("relabels.csv");
    std::fs::write(&file, want).unwrap();
    ok(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
    ]);
    let c = labels_of(&work, "synth-704");
    let frames = c["frame_index"].as_array().unwrap().len();
    for i in 0..frames {
        let t = c["t"][i].as_f64().unwrap();
        let mine = changed.iter().any(|&j| {
            let a = turns[j]["t_start"].as_f64().unwrap();
            let b = (a + 2.0).min(turns[j]["t_end"].as_f64().unwrap());
            t >= a - 1e-6 && t < b - 1e-6
        });
        let multi = c["left"][i] == true && c["right"][i] == true;
        assert_eq!(multi, mine, "frame {}", c["frame_index"][i]);
    }
}
