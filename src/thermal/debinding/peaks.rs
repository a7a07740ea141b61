//! DTG peaks: local maxima of the mass-loss rate.

use super::super::program::{KELVIN_OFFSET, Timeline};
use super::{DebindPoint, RatePeak};

/// Local maxima of the rate above 5 % of the highest, refined by a parabola through the three
/// samples around each (temperature from the program at the refined time).
pub(super) fn find_peaks(curve: &[DebindPoint], timeline: &Timeline) -> Vec<RatePeak> {
    let max = curve.iter().map(|p| p.rate_pct_per_min).fold(0.0, f64::max);
    let mut peaks = Vec::new();
    if max <= 0.0 {
        return peaks;
    }
    for i in 1..curve.len().saturating_sub(1) {
        let (a, b, c) = (curve[i - 1], curve[i], curve[i + 1]);
        if b.rate_pct_per_min > a.rate_pct_per_min
            && b.rate_pct_per_min >= c.rate_pct_per_min
            && b.rate_pct_per_min > 0.05 * max
        {
            let (t0, t1, t2) = (a.time_min, b.time_min, c.time_min);
            let (y0, y1, y2) = (a.rate_pct_per_min, b.rate_pct_per_min, c.rate_pct_per_min);
            // Vertex of the parabola through three (possibly uneven) points.
            let d1 = (y1 - y0) / (t1 - t0);
            let d2 = (y2 - y1) / (t2 - t1);
            let curv = (d2 - d1) / (t2 - t0);
            let tv = if curv < 0.0 {
                (0.5 * (t0 + t1) - d1 / (2.0 * curv)).clamp(t0, t2)
            } else {
                t1
            };
            peaks.push(RatePeak {
                temp_c: timeline.temp_k(tv * 60.0) - KELVIN_OFFSET,
                time_min: tv,
                rate_pct_per_min: b.rate_pct_per_min,
            });
        }
    }
    peaks
}
