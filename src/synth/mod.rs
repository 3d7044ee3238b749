//! Synthetic sessions with a known body-heading trajectory, for tests, demos and users' CI.
//!
//! A walker follows straight stretches joined by turns of ±30/45/90/180°. The phone rides on the
//! chest (portrait, camera ahead), is held flat or tilted toward the face, or sits in a trouser
//! pocket or a swinging hand (`Mount`), at a fixed tilt, and sees gait sway, bounce,
//! sensor noise and gyro bias, a hard-iron offset, and optional indoor magnetic disturbances.
//! The expected labels come from the body heading alone.

pub mod files;
pub mod outdoor;

pub mod video;

pub use crate::rng::Rng;

use crate::angle::{wrap180, wrap360};
use crate::labels::{classify, frame_time, LabelParams, Turn};
use nalgebra::{Rotation3, Vector3};
use std::f64::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mount {
    /// Portrait on a lanyard, screen toward the walker: forward is −z.
    Chest,
    /// Held flat in front, screen up: forward is +y.
    Flat,
    /// Held in front, screen tilted 40° (plus `tilt_deg`) toward the face, with a ±3° swing at
    /// the stride rate.
    Hand,
    /// Upright in a front trouser pocket, screen against the thigh, swinging ±30° about the
    /// body's right axis at the stride rate (half the step rate) as the thigh does.
    Pocket,
    /// Upright in a hand that swings at the side, ±55° about the body's right axis at the stride
    /// rate.
    Swing,
}

impl Mount {
    /// Amplitude of the attitude swing about the body's right axis at the stride rate, degrees.
    pub fn swing_deg(self) -> f64 {
        match self {
            Mount::Chest | Mount::Flat => 0.0,
            Mount::Hand => 3.0,
            Mount::Pocket => 30.0,
            Mount::Swing => 55.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct SynthParams {
    pub seed: u64,
    pub rate_hz: f64,
    pub duration_s: f64,
    /// Unix seconds of the first sample.
    pub start_time: f64,
    /// Body heading at the start: rotates the whole walk about the vertical.
    pub heading0_deg: f64,
    pub mount: Mount,
    /// Fixed tilt of the phone on its mount, about the body's right axis.
    pub tilt_deg: f64,
    /// Gait sway amplitude, degrees of yaw at half the step rate.
    pub sway_deg: f64,
    pub step_hz: f64,
    /// Vertical bounce amplitude, m/s².
    pub bounce: f64,
    /// Scale of the sensor noise and gyro bias; 0 turns them off.
    pub noise: f64,
    pub hard_iron: bool,
    pub disturbances: bool,
    /// Random jitter of sample times, as a fraction of the nominal interval.
    pub jitter: f64,
    /// Where the frame grid starts, seconds after the first sample: the video's first frame
    /// when the session has video (may be negative), else 0.
    pub grid_offset_s: f64,
    /// A street walk: blocks of 25-45 s between turns of ±30/45/90° (no U-turns, as Maps
    /// routes have none), with gps.csv and directions.json.
    pub outdoor: bool,
    /// Seconds of handling before the walk and after it (`--handling`): the phone turned and
    /// tilted by hand, without steps, then held still in the walk's pose for the last (first)
    /// 1.5 s. The walk itself is unchanged: the same samples at the same times.
    pub handling_s: f64,
}

impl Default for SynthParams {
    fn default() -> Self {
        SynthParams {
            seed: 1,
            rate_hz: 10.0,
            duration_s: 120.0,
            start_time: 1_700_000_000.0,
            heading0_deg: 30.0,
            mount: Mount::Chest,
            tilt_deg: 10.0,
            sway_deg: 3.0,
            step_hz: 1.6,
            bounce: 1.5,
            noise: 1.0,
            hard_iron: true,
            disturbances: true,
            jitter: 0.2,
            grid_offset_s: 0.0,
            outdoor: false,
            handling_s: 0.0,
        }
    }
}

/// One turn of the walker: starts at `t0` (seconds from the start), lasts `dur`, turns `angle`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnEvent {
    pub t0: f64,
    pub dur: f64,
    pub angle: f64,
}

/// A sample row of `sensors.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub t: f64,
    pub acc: Vector3<f64>,
    pub gyr: Vector3<f64>,
    pub mag: Vector3<f64>,
    pub steps: f64,
}

/// The expected label of one grid frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    pub frame_index: u32,
    pub t: f64,
    pub heading_deg: f64,
    pub delta_deg: f64,
    pub turn: Turn,
}

#[derive(Debug, Clone)]
pub struct Synthetic {
    /// The phase of the heading sway (gait), radians.
    pub sway_phase: f64,
    pub turns: Vec<TurnEvent>,
    pub rows: Vec<Row>,
    pub truth: Vec<Truth>,
}

/// The planned walk: straight stretches of 4–9 s between turns.
pub fn plan_turns(rng: &mut Rng, duration: f64, outdoor: bool) -> Vec<TurnEvent> {
    let mut turns = Vec::new();
    let (first, gap) = if outdoor {
        ((15.0, 25.0), (25.0, 45.0))
    } else {
        ((4.0, 8.0), (4.0, 9.0))
    };
    let mut t = rng.range(first.0, first.1);
    loop {
        let mag = if outdoor {
            rng.pick(&[30.0, 45.0, 90.0, 90.0])
        } else {
            rng.pick(&[30.0, 45.0, 90.0, 90.0, 180.0])
        };
        let dur = match mag as i64 {
            30 | 45 => rng.range(1.5, 2.5),
            90 => rng.range(1.8, 3.0),
            _ => rng.range(3.0, 4.0),
        };
        if t + dur + 3.0 > duration {
            break;
        }
        let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
        turns.push(TurnEvent {
            t0: t,
            dur,
            angle: sign * mag,
        });
        t += dur + rng.range(gap.0, gap.1);
    }
    turns
}

/// Body heading (degrees, unwrapped) and its rate (deg/s) at time `t` from the start.
/// Each turn has a raised-cosine rate profile.
pub fn body_heading(turns: &[TurnEvent], h0: f64, t: f64) -> (f64, f64) {
    let mut h = h0;
    let mut rate = 0.0;
    for e in turns {
        if t >= e.t0 + e.dur {
            h += e.angle;
        } else if t > e.t0 {
            let x = (t - e.t0) / e.dur;
            h += e.angle * (x - (2.0 * PI * x).sin() / (2.0 * PI));
            rate += e.angle / e.dur * (1.0 - (2.0 * PI * x).cos());
        }
    }
    (h, rate)
}

impl Synthetic {
    /// The heading the camera faces at `t` seconds from the first sample, degrees (unwrapped):
    /// the body's heading plus the gait sway, as the sensors see it.
    pub fn camera_heading(&self, p: &SynthParams, t: f64) -> f64 {
        let (hb, _) = body_heading(&self.turns, p.heading0_deg, t);
        hb + p.sway_deg * (2.0 * PI * p.step_hz / 2.0 * t + self.sway_phase).sin()
    }
}

/// A magnetic disturbance: a horizontal world-frame field pulse with a smooth envelope.
#[derive(Debug, Clone, Copy)]
struct Pulse {
    t0: f64,
    dur: f64,
    field: Vector3<f64>,
}

/// Earth's field in world coordinates (east, north, up), µT: 20 north and 40 down.
pub const EARTH_FIELD: [f64; 3] = [0.0, 20.0, -40.0];
const G: f64 = 9.81;

pub fn generate(p: &SynthParams) -> Synthetic {
    let mut rng = Rng::new(p.seed);
    let turns = plan_turns(&mut rng, p.duration_s, p.outdoor);
    let sway_phase = rng.range(0.0, 2.0 * PI);
    let gyro_bias = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.01 * p.noise;
    let hard_iron = if p.hard_iron {
        Vector3::new(
            rng.range(-30.0, 30.0),
            rng.range(-30.0, 30.0),
            rng.range(-30.0, 30.0),
        )
    } else {
        Vector3::zeros()
    };
    let mut pulses = Vec::new();
    if p.disturbances {
        let mut t = rng.range(2.0, 8.0);
        while t < p.duration_s {
            let a = rng.range(0.0, 2.0 * PI);
            let s = rng.range(5.0, 10.0);
            pulses.push(Pulse {
                t0: t,
                dur: rng.range(1.0, 2.0),
                field: Vector3::new(a.cos() * s, a.sin() * s, 0.0),
            });
            t += rng.range(6.0, 15.0);
        }
    }
    let mount = mount_rotation(p.mount, p.tilt_deg);
    let earth = Vector3::from(EARTH_FIELD);
    let orientation = |t: f64| -> Rotation3<f64> {
        let (hb, _) = body_heading(&turns, p.heading0_deg, t);
        let sway = p.sway_deg * (2.0 * PI * p.step_hz / 2.0 * t + sway_phase).sin();
        // Small pitch and roll wobble at the step rate, as a lanyard swings.
        let wob = 1.5f64.to_radians() * (2.0 * PI * p.step_hz * t).sin();
        let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), -(hb + sway).to_radians());
        let wobble = Rotation3::from_axis_angle(&Vector3::x_axis(), wob)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), 0.5 * wob);
        if p.mount.swing_deg() == 0.0 {
            return yaw * wobble * mount;
        }
        // The limb's swing at the stride rate, about the body's right axis.
        let a = p.mount.swing_deg().to_radians() * (2.0 * PI * p.step_hz / 2.0 * t).sin();
        yaw * wobble * Rotation3::from_axis_angle(&Vector3::x_axis(), a) * mount
    };

    let n = (p.duration_s * p.rate_hz).floor() as usize + 1;
    let mut rows = Vec::with_capacity(n);
    let speed = 1.0;
    for i in 0..n {
        let jitter = if i == 0 {
            0.0
        } else {
            p.jitter * rng.range(-0.5, 0.5)
        };
        let t = (i as f64 + jitter) / p.rate_hz;
        let r = orientation(t);
        // Angular velocity in the device frame from the orientation's derivative.
        let h = 1e-4;
        let dr = orientation(t - h).inverse() * orientation(t + h);
        let gyr = dr.scaled_axis() / (2.0 * h);
        let (hb, rate) = body_heading(&turns, p.heading0_deg, t);
        let hr = hb.to_radians();
        let fwd = Vector3::new(hr.sin(), hr.cos(), 0.0);
        let right = Vector3::new(hr.cos(), -hr.sin(), 0.0);
        let step = 2.0 * PI * p.step_hz * t;
        let lin = Vector3::z() * p.bounce * step.sin()
            + fwd * 0.5 * p.bounce * (step + 1.0).sin()
            + right * speed * rate.to_radians();
        let acc = r.inverse() * (lin + Vector3::z() * G);
        let mut field = earth;
        for q in &pulses {
            if t > q.t0 && t < q.t0 + q.dur {
                let x = (t - q.t0) / q.dur;
                field += q.field * 0.5 * (1.0 - (2.0 * PI * x).cos());
            }
        }
        let mag = r.inverse() * field + hard_iron;
        let noise = |s: f64, rng: &mut Rng| {
            Vector3::new(rng.normal(), rng.normal(), rng.normal()) * s * p.noise
        };
        rows.push(Row {
            t: p.start_time + t,
            acc: acc + noise(0.05, &mut rng),
            gyr: gyr + gyro_bias + noise(0.005, &mut rng),
            mag: mag + noise(0.4, &mut rng),
            steps: (t * p.step_hz).floor(),
        });
    }
    let mut truth = truth_labels(
        &turns,
        p,
        &LabelParams::default(),
        rows.last().map(|r| r.t).unwrap_or(p.start_time),
    );
    if p.handling_s > 0.0 {
        let end = rows.last().map_or(0.0, |r| r.t - p.start_time);
        let hand = Handling {
            p,
            start_pose: orientation(0.0),
            end_pose: orientation(end),
            end,
            earth,
            hard_iron,
        };
        rows = hand.around(rows);
        // The frame grid now starts at the handling's first sample.
        let shift = (p.handling_s * LabelParams::default().fps).round() as u32;
        truth.iter_mut().for_each(|t| t.frame_index += shift);
    }
    Synthetic {
        sway_phase,
        turns,
        rows,
        truth,
    }
}

/// The phone being handled before the walk and after it (`SynthParams::handling_s`).
struct Handling<'a> {
    p: &'a SynthParams,
    /// The device-to-world rotations where the walk starts and ends.
    start_pose: Rotation3<f64>,
    end_pose: Rotation3<f64>,
    /// The walk's last sample, seconds from its first.
    end: f64,
    earth: Vector3<f64>,
    hard_iron: Vector3<f64>,
}

/// The handling holds the walk's pose still for this long next to the walk, s.
const HOLD_S: f64 = 1.5;

impl Handling<'_> {
    /// `walk` with the handling's samples before and after it.
    fn around(&self, walk: Vec<Row>) -> Vec<Row> {
        let p = self.p;
        let n = (p.handling_s * p.rate_hz).round() as usize;
        // Its own generator: the walk's samples and noise stay as they are without handling.
        let mut rng = Rng::new(p.seed ^ 0x4841_4e44_4c45);
        let mut rows = Vec::with_capacity(walk.len() + 2 * n);
        for k in 0..n {
            let t = -((n - k) as f64) / p.rate_hz;
            rows.push(self.row(t, -t, &self.start_pose, 0.0, &mut rng));
        }
        let steps = walk.last().map_or(0.0, |r| r.steps);
        rows.extend(walk);
        for k in 1..=n {
            let t = self.end + k as f64 / p.rate_hz;
            rows.push(self.row(t, t - self.end, &self.end_pose, steps, &mut rng));
        }
        rows
    }

    /// The hand's rotation `away` seconds from the walk: still for HOLD_S, then turning (up to
    /// 60° about the vertical) and tilting (up to 45° about the device's x axis) smoothly.
    fn hand(&self, away: f64) -> (f64, f64) {
        let span = (self.p.handling_s - HOLD_S).max(0.1);
        let u = ((away - HOLD_S) / span).clamp(0.0, 1.0);
        let bump = (PI * u).sin().powi(2);
        (
            60f64.to_radians() * bump * (1.7 * PI * u).sin(),
            45f64.to_radians() * bump,
        )
    }

    fn pose(&self, away: f64, base: &Rotation3<f64>) -> Rotation3<f64> {
        let (yaw, tilt) = self.hand(away);
        Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
            * base
            * Rotation3::from_axis_angle(&Vector3::x_axis(), tilt)
    }

    /// One sample at `t` seconds from the walk's start, `away` seconds from the walk.
    fn row(&self, t: f64, away: f64, base: &Rotation3<f64>, steps: f64, rng: &mut Rng) -> Row {
        let p = self.p;
        let r = self.pose(away, base);
        let h = 1e-4;
        // `away` grows away from the walk on both sides; the derivative is taken in time.
        let dir = if t < 0.0 { -1.0 } else { 1.0 };
        let dr = self.pose(away - dir * h, base).inverse() * self.pose(away + dir * h, base);
        let gyr = dr.scaled_axis() / (2.0 * h);
        // The hand's own small, slow movements: horizontal, no gait in them.
        let hand = Vector3::new(
            0.3 * (2.0 * PI * 0.37 * t).sin(),
            0.3 * (2.0 * PI * 0.71 * t + 1.0).sin(),
            0.0,
        );
        let noise = |s: f64, rng: &mut Rng| {
            Vector3::new(rng.normal(), rng.normal(), rng.normal()) * s * p.noise
        };
        Row {
            t: p.start_time + t,
            acc: r.inverse() * (hand + Vector3::z() * G) + noise(0.05, rng),
            gyr: gyr + noise(0.005, rng),
            mag: r.inverse() * self.earth + self.hard_iron + noise(0.4, rng),
            steps,
        }
    }
}

/// Device-to-body rotation of the mount; body axes are x right, y forward, z up.
pub fn mount_rotation(m: Mount, tilt_deg: f64) -> Rotation3<f64> {
    let tilt = Rotation3::from_axis_angle(&Vector3::x_axis(), tilt_deg.to_radians());
    let base = match m {
        // Device x = right, y = up, z = backward.
        Mount::Chest | Mount::Pocket | Mount::Swing => {
            Rotation3::from_axis_angle(&Vector3::x_axis(), PI / 2.0)
        }
        Mount::Flat => Rotation3::identity(),
        // Screen up, the top edge raised 40° toward the face.
        Mount::Hand => Rotation3::from_axis_angle(&Vector3::x_axis(), 40f64.to_radians()),
    };
    tilt * base
}

/// Expected labels on the grid (from the first sample, or the video's first frame), for frames
/// whose time and window lie in the recording.
pub fn truth_labels(
    turns: &[TurnEvent],
    p: &SynthParams,
    lp: &LabelParams,
    t_last: f64,
) -> Vec<Truth> {
    let mut out = Vec::new();
    let mut k = 0u32;
    loop {
        let t = frame_time(p.start_time + p.grid_offset_s, k, lp.fps);
        if t + lp.horizon_s > t_last {
            break;
        }
        // Frames before the first sample have no label (see docs/labels.md, coverage).
        if t < p.start_time {
            k += 1;
            continue;
        }
        let rel = t - p.start_time;
        let (h_now, _) = body_heading(turns, p.heading0_deg, rel);
        let (h_b, _) = body_heading(turns, p.heading0_deg, rel + lp.horizon_s);
        let (h_a, _) = body_heading(turns, p.heading0_deg, rel + lp.horizon_s - lp.window_s);
        let delta = wrap180(h_b - h_a);
        out.push(Truth {
            frame_index: k,
            t,
            heading_deg: wrap360(h_now),
            delta_deg: delta,
            turn: classify(delta, lp.threshold_deg),
        });
        k += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn turn_profile_reaches_its_angle() {
        let turns = [TurnEvent {
            t0: 1.0,
            dur: 2.0,
            angle: 90.0,
        }];
        assert_abs_diff_eq!(body_heading(&turns, 10.0, 0.5).0, 10.0);
        assert_abs_diff_eq!(body_heading(&turns, 10.0, 2.0).0, 55.0, epsilon = 1e-9);
        assert_abs_diff_eq!(body_heading(&turns, 10.0, 3.5).0, 100.0);
        // Peak rate is twice the mean rate, mid-turn.
        assert_abs_diff_eq!(body_heading(&turns, 10.0, 2.0).1, 90.0, epsilon = 1e-9);
    }

    #[test]
    fn readings_are_physical() {
        let s = generate(&SynthParams {
            duration_s: 20.0,
            ..Default::default()
        });
        for r in &s.rows {
            assert!((r.acc.norm() - G).abs() < 4.0, "{}", r.acc.norm());
        }
        // A chest phone has y up: the mean accelerometer points along +y.
        let mean: Vector3<f64> =
            s.rows.iter().map(|r| r.acc).sum::<Vector3<f64>>() / s.rows.len() as f64;
        assert_eq!(mean.iamax(), 1);
        assert!(mean.y > 9.0);
    }

    #[test]
    fn gyro_matches_turn_rate() {
        // Noise-free, no sway: the gyro about up integrates to the planned turns.
        let p = SynthParams {
            noise: 0.0,
            sway_deg: 0.0,
            tilt_deg: 25.0,
            jitter: 0.0,
            rate_hz: 100.0,
            ..Default::default()
        };
        let s = generate(&p);
        let up = mount_rotation(p.mount, p.tilt_deg).inverse() * Vector3::z();
        let dt = 1.0 / p.rate_hz;
        let yaw: f64 = s
            .rows
            .iter()
            .map(|r| -r.gyr.dot(&up).to_degrees() * dt)
            .sum();
        let planned: f64 = s.turns.iter().map(|e| e.angle).sum();
        assert!((yaw - planned).abs() < 2.0, "yaw {yaw} planned {planned}");
    }
}
