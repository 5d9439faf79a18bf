//! The drive plan of the mobile-mapping mission (see the parent module doc): segments of
//! constant speed and heading rate, with the times of the sides where points are placed, the
//! GNSS shift windows and the outages refer to.

use std::f64::consts::FRAC_PI_2;

use orient_ins::trajectory::{Plan, Segment};

use super::spec::{MobileMappingSpec, Part};

/// A plan under construction with the times of its segments.
pub(super) struct Builder {
    segments: Vec<Segment>,
    t: f64,
}

impl Builder {
    /// Appends a segment; returns its `(start, end)` time.
    fn push(&mut self, duration: f64, speed: f64, heading_rate: f64) -> (f64, f64) {
        self.segments.push(Segment {
            duration,
            speed,
            heading_rate,
            vertical_speed: 0.0,
        });
        let start = self.t;
        self.t += duration;
        (start, self.t)
    }

    /// A 90° right turn at `speed` on radius `r`.
    fn turn(&mut self, speed: f64, r: f64) -> (f64, f64) {
        let rate = speed / r;
        self.push(FRAC_PI_2 / rate, speed, rate)
    }
}

/// The straight stretch of one side: from the end of the turn before it (or the stretch's own
/// start) to the start of the turn after it (s), and its fast straight's start.
#[derive(Debug, Clone, Copy)]
pub(super) struct Side {
    pub(super) part: Part,
    pub(super) side: usize,
    pub(super) straight: (f64, f64),
    pub(super) fast_start: f64,
}

pub(super) struct PlannedRun {
    pub(super) plan: Plan,
    /// Range loop 2's sides, then the last survey pass's sides (the common path of the
    /// repeated circuits, where the points are placed).
    pub(super) placement: Vec<Side>,
    /// Every survey side of every pass.
    pub(super) survey_sides: Vec<Side>,
    /// Range images: from, to (s).
    pub(super) range_images: (f64, f64),
    /// Survey pass windows (s): from the time the pass is on the common path to the start of
    /// its last turn.
    pub(super) pass_windows: Vec<(f64, f64)>,
    /// Start of the last turn of each pass and the end of the run (s).
    pub(super) pass_turn_starts: Vec<f64>,
}

/// Duration of the fast straight of a side `[A: v_t, T+1][F: v_f][C: v_t, T+1]` of straight
/// length `length`: the speed blends over the transition `T` with the smoothstep, whose mean is
/// ½, so a segment of duration `D` at `v` entered from `u` covers `(u+v)T/2 + v(D−T)`.
pub(super) fn fast_duration(length: f64, v_t: f64, v_f: f64, t: f64) -> f64 {
    let fixed = v_t * (t + 2.0) + (v_t + v_f) * t;
    t + (length - fixed) / v_f
}

pub(super) fn plan_run(spec: &MobileMappingSpec) -> PlannedRun {
    let t = spec.transition;
    let (r, s) = (&spec.range, &spec.survey);
    let mut b = Builder {
        segments: Vec::new(),
        t: 0.0,
    };
    b.push(spec.static_s, 0.0, 0.0);
    let range_images = (spec.static_s - 10.0, 0.0);
    // Loop 1: each side [A: slow][stop][B: slow][turn]; A + B cover side_m.
    let half = r.side_m / (2.0 * r.slow_speed);
    assert!(
        half >= t && r.stop_s >= t,
        "range sides too short for the transitions"
    );
    for _ in 0..4 {
        b.push(half, r.slow_speed, 0.0);
        b.push(r.stop_s, 0.0, 0.0);
        b.push(half, r.slow_speed, 0.0);
        b.turn(r.slow_speed, r.turn_radius_m);
    }
    // Loop 2: [A: slow, T+1][F: fast][C: slow, T+1][turn].
    let d_fast = fast_duration(r.side_m, r.slow_speed, r.fast_speed, t);
    assert!(
        d_fast >= t,
        "range side too short for the fast speed ({d_fast:.1} s)"
    );
    let mut placement = Vec::new();
    let mut prev_turn_end = b.t;
    for side in 0..4 {
        b.push(t + 1.0, r.slow_speed, 0.0);
        let (fast_start, _) = b.push(d_fast, r.fast_speed, 0.0);
        b.push(t + 1.0, r.slow_speed, 0.0);
        let (turn_start, turn_end) = b.turn(r.slow_speed, r.turn_radius_m);
        placement.push(Side {
            part: Part::Range,
            side,
            straight: (prev_turn_end + t, turn_start),
            fast_start,
        });
        prev_turn_end = turn_end;
    }
    let range_end = b.t;
    let range_images = (range_images.0, range_end);
    // Transit: on the range's first line to the survey, entering the circuit's first side.
    let d_side = |length: f64| fast_duration(length, s.turn_speed, s.speed, t);
    let transit = s.long_side_m + s.gap_m;
    b.push(t + 1.0, r.slow_speed, 0.0);
    // [slow → survey speed][survey speed][turn speed, T+1]: (v_t+v)T/2 + v(D−T) + (v+v_ts)T/2
    // + v_ts(T+1) − ... solved for D with the first segment's slow speed.
    let fixed = r.slow_speed * (t + 1.0)
        + (r.slow_speed + s.speed) * t / 2.0
        + (s.speed + s.turn_speed) * t / 2.0
        + s.turn_speed;
    let d_transit = t + (transit - fixed) / s.speed;
    let (transit_fast, _) = b.push(d_transit, s.speed, 0.0);
    b.push(t + 1.0, s.turn_speed, 0.0);
    let mut survey_sides = Vec::new();
    let mut pass_turn_starts = Vec::new();
    let (first_turn_start, mut prev_turn_end) = b.turn(s.turn_speed, s.turn_radius_m);
    survey_sides.push(Side {
        part: Part::Survey(0),
        side: 0,
        straight: (transit_fast, first_turn_start),
        fast_start: transit_fast,
    });
    for pass in 0..s.passes {
        let first = if pass == 0 { 1 } else { 0 };
        for side in first..4 {
            let length = if side % 2 == 0 {
                s.long_side_m
            } else {
                s.short_side_m
            };
            let d = d_side(length);
            assert!(d >= t, "survey side too short for its speed ({d:.1} s)");
            b.push(t + 1.0, s.turn_speed, 0.0);
            let (fast_start, _) = b.push(d, s.speed, 0.0);
            b.push(t + 1.0, s.turn_speed, 0.0);
            let last = pass + 1 == s.passes && side == 3;
            let (turn_start, turn_end) = if last {
                // The run ends on the first line: no turn, a straight and a stop.
                let end = b.push(10.0, s.turn_speed, 0.0);
                (end.0, end.1)
            } else {
                b.turn(s.turn_speed, s.turn_radius_m)
            };
            survey_sides.push(Side {
                part: Part::Survey(pass),
                side,
                straight: (prev_turn_end + t, turn_start),
                fast_start,
            });
            if side == 3 {
                pass_turn_starts.push(turn_start);
            }
            prev_turn_end = turn_end;
        }
    }
    b.push(20.0, 0.0, 0.0);
    // Pass windows: pass p is on the common path from the end of the previous pass's last
    // turn (pass 0: when it reaches the start of the last pass's first side, set by the caller
    // from the truth) to the start of its own last turn.
    let mut pass_windows = Vec::new();
    for (p, &end) in pass_turn_starts.iter().enumerate() {
        let from = if p == 0 {
            transit_fast
        } else {
            survey_sides
                .iter()
                .find(|sd| sd.part == Part::Survey(p) && sd.side == 0)
                .map_or(0.0, |sd| sd.straight.0 - t)
        };
        pass_windows.push((from, end));
    }
    for sd in &survey_sides {
        if sd.part == Part::Survey(s.passes - 1) {
            placement.push(*sd);
        }
    }
    PlannedRun {
        plan: Plan {
            start: spec.start,
            heading: spec.heading,
            segments: b.segments,
            transition: t,
            coordinated_turns: false,
        },
        placement,
        survey_sides,
        range_images,
        pass_windows,
        pass_turn_starts,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aims::ELLIPSOID;
    use orient_ins::trajectory::simulate_consistent;
    use orient_ins::{Geodetic, LocalFrame};

    #[test]
    fn fast_duration_matches_the_plan_distance() {
        // A side [A slow][F fast][C slow] simulated with the plan's blends covers its length.
        let (vt, vf, t) = (3.0, 7.0, 3.0);
        let d = fast_duration(60.0, vt, vf, t);
        let seg = |duration, speed| Segment {
            duration,
            speed,
            heading_rate: 0.0,
            vertical_speed: 0.0,
        };
        let plan = Plan {
            start: Geodetic::from_degrees(40.0, -83.0, 200.0),
            heading: 0.0,
            segments: vec![
                seg(10.0, vt),
                seg(t + 1.0, vt),
                seg(d, vf),
                seg(t + 1.0, vt),
                seg(10.0, vt),
            ],
            transition: t,
            coordinated_turns: false,
        };
        let sim = simulate_consistent(&ELLIPSOID, &plan, 50.0);
        let frame = LocalFrame::new(ELLIPSOID, plan.start);
        let at = |time: f64| frame.geodetic_to_enu(&sim.states[(time * 50.0) as usize].position);
        let covered = (at(10.0 + 2.0 * (t + 1.0) + d) - at(10.0)).norm();
        assert!((covered - 60.0).abs() < 0.01, "{covered}");
    }
}
