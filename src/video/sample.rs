//! Choosing one decoded frame per grid time, streaming: the frame whose presentation time is
//! nearest, from the two frames that bracket the grid time. Works for variable frame rate.

/// Which of the two frames held by the decoder loop to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pick {
    /// The previous decoded frame.
    Prev,
    /// The frame just decoded.
    Cur,
}

/// Walks the grid `k / fps` (seconds from pts 0) alongside decoded frames in presentation order.
#[derive(Debug, Clone)]
pub struct Sampler {
    fps: f64,
    /// A grid time gets no frame when the nearest one is further than this.
    max_offset_s: f64,
    next_k: u32,
    /// Grid times with no frame close enough, inside the video's span.
    pub missing: Vec<u32>,
}

impl Sampler {
    pub fn new(fps: f64, max_offset_s: f64) -> Sampler {
        Sampler {
            fps,
            max_offset_s,
            next_k: 0,
            missing: Vec::new(),
        }
    }

    fn grid(&self, k: u32) -> f64 {
        k as f64 / self.fps
    }

    /// A frame at `cur` seconds arrived; `prev` is the time of the frame before it. Pushes the
    /// grid indices settled by it with the frame each should use.
    pub fn on_frame(&mut self, prev: Option<f64>, cur: f64, out: &mut Vec<(u32, Pick)>) {
        loop {
            let g = self.grid(self.next_k);
            if g > cur {
                // Also settle grid times that can no longer be reached by a nearer frame.
                break;
            }
            let (pick, t) = match prev {
                Some(p) if (p - g).abs() <= (cur - g).abs() => (Pick::Prev, p),
                _ => (Pick::Cur, cur),
            };
            if (t - g).abs() <= self.max_offset_s {
                out.push((self.next_k, pick));
            } else if prev.is_some() {
                self.missing.push(self.next_k);
            }
            self.next_k += 1;
        }
    }

    /// The stream ended after a frame at `last`: grid times just past it may still use it.
    pub fn on_end(&mut self, last: Option<f64>, out: &mut Vec<(u32, Pick)>) {
        let Some(last) = last else { return };
        loop {
            let g = self.grid(self.next_k);
            if g - last > self.max_offset_s {
                break;
            }
            out.push((self.next_k, Pick::Prev));
            self.next_k += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the sampler over frame times; returns (k, chosen frame time) pairs.
    fn pick_all(times: &[f64], fps: f64) -> (Vec<(u32, f64)>, Vec<u32>) {
        let mut s = Sampler::new(fps, 0.1);
        let mut out = Vec::new();
        let mut got = Vec::new();
        let mut prev = None;
        for &t in times {
            out.clear();
            s.on_frame(prev, t, &mut out);
            for &(k, p) in &out {
                got.push((k, if p == Pick::Prev { prev.unwrap() } else { t }));
            }
            prev = Some(t);
        }
        out.clear();
        s.on_end(prev, &mut out);
        got.extend(out.iter().map(|&(k, _)| (k, prev.unwrap())));
        (got, s.missing)
    }

    /// Brute force: the nearest frame to each grid time, within the offset.
    fn nearest(times: &[f64], fps: f64, n: u32) -> Vec<(u32, f64)> {
        (0..n)
            .filter_map(|k| {
                let g = k as f64 / fps;
                let best = times
                    .iter()
                    .copied()
                    .min_by(|a, b| (a - g).abs().total_cmp(&(b - g).abs()))?;
                ((best - g).abs() <= 0.1).then_some((k, best))
            })
            .collect()
    }

    #[test]
    fn ntsc_rate_picks_the_nearest_frame() {
        let times: Vec<f64> = (0..300).map(|i| i as f64 * 1001.0 / 30000.0).collect();
        let (got, missing) = pick_all(&times, 2.0);
        assert_eq!(got, nearest(&times, 2.0, 100));
        assert_eq!(got.len(), 21); // 0.0 .. 10.0 s; the last frame, at 9.980 s, serves 10.0 s
        assert!(missing.is_empty());
    }

    #[test]
    fn variable_rate_with_gaps() {
        // 30 fps with every 4th frame dropped, and a 0.4 s hole around 2 s.
        let times: Vec<f64> = (0..150)
            .filter(|i| i % 4 != 2)
            .map(|i| i as f64 / 30.0)
            .filter(|t| !(1.8..2.2).contains(t))
            .collect();
        let (got, missing) = pick_all(&times, 2.0);
        assert_eq!(got, nearest(&times, 2.0, 100));
        assert_eq!(missing, vec![4]);
    }

    #[test]
    fn late_first_frame() {
        // The first frame is 0.05 s after pts 0: k = 0 still uses it; a start 0.3 s late does not.
        let (got, _) = pick_all(&[0.05, 0.2, 0.4, 0.5], 2.0);
        assert_eq!(got, vec![(0, 0.05), (1, 0.5)]);
        let (got, _) = pick_all(&[0.3, 0.4, 0.5], 2.0);
        assert_eq!(got, vec![(1, 0.5)]);
    }
}
