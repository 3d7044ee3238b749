//! Curation figures (issue 12, first part): the placement classifier on the real recordings
//! (the synthetic placements are unit tests in src/quality/placement.rs), and the heading's fit
//! to the GPS course on street walks, including one whose GPS belongs to another walk.

mod common;
use aigd::heading::HeadingMethod;
use aigd::import::archive::Export;
use aigd::import::{phyphox, sensorlogger};
use aigd::intent::gps::{clean, GpsCleaning};
use aigd::pipeline::{label_session, LabelOptions};
use aigd::quality::course::{fit, CourseFit, CourseParams};
use aigd::quality::placement::{classify, Placement, PlacementLimits};
use aigd::session::{read_session, SensorChecks};
use common::*;
use std::path::Path;

#[test]
fn the_real_hand_held_walks_are_classified_hand() {
    let lim = PlacementLimits::default();
    // phyphox hallway walk: "held in the hand while walking" (its SOURCE.txt), screen up.
    let h = phyphox::read_export(&realdata("phyphox-hallway-loop"), 1.7e9).unwrap();
    let r = classify(&h, &lim);
    println!("phyphox hallway: {r:?}");
    assert_eq!(r.placement, Placement::Hand, "{r:?}");
    assert!(
        r.swing_deg < 5.0 && r.up_from_screen_normal_deg < 20.0,
        "{r:?}"
    );
    // Sensor Logger mall walk: held in front, tilted about 30° toward the face.
    let mall = realdata("sensorlogger-ronin-mall");
    let mut e = Export::Dir(mall.clone());
    let m = sensorlogger::import(&mut e, Some(sensorlogger::Signs::Android), &mall).unwrap();
    let r = classify(&m.sensors, &lim);
    println!("Sensor Logger mall: {r:?}");
    assert_eq!(r.placement, Placement::Hand, "{r:?}");
    // The iOS export in tests/data is a phone waved about, not carried: no placement.
    let ios = root().join("tests/data/sensorlogger-ios-uncalibrated");
    let mut e = Export::Dir(ios.clone());
    let m = sensorlogger::import(&mut e, Some(sensorlogger::Signs::Ios), &ios).unwrap();
    let r = classify(&m.sensors, &lim);
    println!("iOS uncalibrated: {r:?}");
    assert_eq!(r.placement, Placement::Unknown, "{r:?}");
    assert!(r.swing_deg > 42.0, "{r:?}");
}

/// The fit of a session's heading (by `method`) to its GPS course.
fn course_fit(dir: &Path, method: HeadingMethod) -> Option<CourseFit> {
    let s = read_session(dir, SensorChecks::default()).unwrap();
    let o = LabelOptions {
        method,
        ..LabelOptions::default()
    };
    let (l, _) = label_session(&s, &o).unwrap();
    let frames: Vec<(f64, f64)> = l.frames.iter().map(|f| (f.t, f.heading_deg)).collect();
    let fixes = clean(s.gps.as_deref().unwrap(), &GpsCleaning::default()).fixes;
    fit(
        &frames,
        &fixes,
        &CourseParams::default(),
        method == HeadingMethod::Gyro,
    )
}

#[test]
fn a_street_walks_heading_follows_its_gps_course_and_another_walks_does_not() {
    let t = tempfile::tempdir().unwrap();
    let a = synth(
        &t.path().join("a"),
        61,
        &[
            "--duration",
            "400",
            "--rate",
            "50",
            "--environment",
            "outdoor",
        ],
    );
    let b = synth(
        &t.path().join("b"),
        62,
        &[
            "--duration",
            "400",
            "--rate",
            "50",
            "--environment",
            "outdoor",
        ],
    );
    for m in [HeadingMethod::Fused, HeadingMethod::Gyro] {
        let f = course_fit(&a, m).expect("enough straight windows");
        println!("street walk, {m}: {f:?}");
        // 5 m of independent GPS noise per fix at 1 m/s: about 18° expected from the course alone.
        assert!(f.rmse_deg < 25.0 && f.windows >= 5, "{m}: {f:?}");
    }
    // The same sensors with the other walk's GPS.
    std::fs::copy(b.join("gps.csv"), a.join("gps.csv")).unwrap();
    let f = course_fit(&a, HeadingMethod::Fused);
    println!("street walk with another walk's GPS: {f:?}");
    assert!(f.is_none_or(|f| f.rmse_deg > 30.0), "{f:?}");
}
