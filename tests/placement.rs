//! The placement classifier on the real recordings (issue 12, first part; the synthetic
//! placements are unit tests in src/quality/placement.rs).

mod common;
use aigd::import::archive::Export;
use aigd::import::{phyphox, sensorlogger};
use aigd::quality::placement::{classify, Placement, PlacementLimits};
use common::*;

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
