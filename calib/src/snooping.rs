//! Data snooping (Baarda): after an adjustment, the observation with the largest normalised
//! residual `|w|` ([`orient_ba::reliability`]) is rejected when `|w|` exceeds the critical
//! value of the two-sided w-test, and the network is adjusted again from its adjusted values;
//! one observation per round, until no `|w|` exceeds it or the rejection limit is reached.
//!
//! * [`SnoopTest::Tau`] (default): Pope's τ-test, `τ = w / σ̂0` with the a-posteriori σ0 of
//!   the same adjustment, critical value [`orient_ba::reliability::critical_tau`] (≈ 3.29 for
//!   α = 0.1 % and a large redundancy) — for observations whose σ are right only up to a common
//!   factor (camcal's σ0 is 1.6). [`SnoopTest::W`]: Baarda's w-test with the a priori σ0 = 1,
//!   `w ~ N(0, 1)` for a correct observation, critical value `z(1 − α/2)`.
//! * What is rejected: an image point (both coordinates; either may fail the test), a weighted
//!   control point (it becomes a tie point), a distance, a centre prior, a GPS/INS pose
//!   observation (all six components). Components with a redundancy number below
//!   [`orient_ba::reliability::MIN_TESTABLE_REDUNDANCY`] cannot be tested. Fixed control points
//!   are not observations: an error in one shows as its image points failing, and the report
//!   names the point ([`SnoopReport::by_point`]).
//! * A tie point left with one ray cannot be intersected: that ray is rejected with it, and a
//!   tie point without rays takes no part in the adjustment.
//! * MDB and BNR are those of the power β asked for (80 % by default; δ0 = 4.13 with α = 0.1 %).

use orient_ba::models::network::{
    AdjustmentResult, Network, ObservationReliability, Observed, PointKind, RELIABILITY_DELTA0,
};
use orient_ba::reliability::{critical_tau, critical_w, non_centrality, MIN_TESTABLE_REDUNDANCY};

/// The test statistic of data snooping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SnoopTest {
    /// Baarda's w-test: the a priori σ0 = 1.
    W,
    /// Pope's τ-test: the a-posteriori σ0 of each adjustment.
    #[default]
    Tau,
}

impl SnoopTest {
    /// `w` or `tau`.
    pub fn name(self) -> &'static str {
        match self {
            SnoopTest::W => "w",
            SnoopTest::Tau => "tau",
        }
    }
}

/// Options of data snooping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SnoopOptions {
    pub test: SnoopTest,
    /// Significance of the w-test of one observation (two-sided).
    pub alpha: f64,
    /// Power of the test, for the minimal detectable biases.
    pub power: f64,
    /// Most observations rejected (`None`: 10 % of the testable observations).
    pub max_rejections: Option<usize>,
}

impl Default for SnoopOptions {
    fn default() -> Self {
        let (alpha, power) = RELIABILITY_DELTA0;
        Self {
            test: SnoopTest::default(),
            alpha,
            power,
            max_rejections: None,
        }
    }
}

/// One rejected observation.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// The adjustment round after which it was rejected (1: the first adjustment).
    pub round: usize,
    /// `image point`, `control point`, `distance`, `centre prior` or `GPS/INS pose`.
    pub kind: &'static str,
    /// The image's name, for image points, centre priors and GPS/INS poses.
    pub image: Option<String>,
    /// The object point's id, for image points and control points.
    pub point: Option<u64>,
    /// The component whose `|w|` was the largest (`x`, `y`, `X`, …).
    pub component: &'static str,
    pub w: f64,
    /// The test statistic: `w`, or `τ = w / σ̂0`.
    pub statistic: f64,
    /// Its critical value in that round.
    pub critical: f64,
    pub redundancy: f64,
    /// Minimal detectable bias of that component, in [`Rejection::mdb_unit`].
    pub mdb: f64,
    /// `px` (image points), `m` (map units: positions, distances), `deg` (GPS/INS attitude).
    pub mdb_unit: &'static str,
    /// Bias-to-noise ratio of that component.
    pub bnr: f64,
    /// The image of the tie point's last ray, rejected with this one (a point seen in one
    /// image cannot be intersected).
    pub last_ray_image: Option<String>,
}

/// What data snooping did.
#[derive(Debug, Clone, PartialEq)]
pub struct SnoopReport {
    pub options: SnoopOptions,
    /// Critical |w| of the w-test (the τ-test's depends on the redundancy:
    /// [`Rejection::critical`]).
    pub critical_w: f64,
    /// Non-centrality δ0 of the MDBs.
    pub delta0: f64,
    /// The rejection limit applied.
    pub max_rejections: usize,
    pub rejected: Vec<Rejection>,
    /// Whether the limit stopped the rejections while an observation still failed the test.
    pub stopped_at_limit: bool,
    /// The largest remaining test statistic after the last round, its critical value, and what
    /// it belongs to.
    pub largest_remaining: Option<(f64, f64, String)>,
}

impl SnoopReport {
    pub fn new(options: SnoopOptions) -> Self {
        Self {
            options,
            critical_w: critical_w(options.alpha),
            delta0: non_centrality(options.alpha, options.power),
            max_rejections: 0,
            rejected: Vec::new(),
            stopped_at_limit: false,
            largest_remaining: None,
        }
    }

    /// After adjustment `round` of `net` with `result`: rejects the worst observation when it
    /// fails the test and the limit allows, and returns whether it did (adjust again).
    pub fn step(&mut self, net: &mut Network, result: &AdjustmentResult, round: usize) -> bool {
        if round == 1 {
            let testable = result
                .reliability
                .iter()
                .filter(|r| r.figures.redundancy > MIN_TESTABLE_REDUNDANCY)
                .count();
            self.max_rejections = self
                .options
                .max_rejections
                .unwrap_or((testable / 10).max(1));
        }
        let Some(worst) = worst(&result.reliability) else {
            self.largest_remaining = None;
            return false;
        };
        let (statistic, critical) = match self.options.test {
            SnoopTest::W => (worst.figures.w, self.critical_w),
            SnoopTest::Tau => (
                worst.figures.w / result.sigma0,
                critical_tau(self.options.alpha, result.redundancy),
            ),
        };
        self.largest_remaining = Some((statistic.abs(), critical, label(net, worst)));
        if statistic.abs() <= critical || statistic.is_nan() {
            return false;
        }
        if self.rejected.len() >= self.max_rejections {
            self.stopped_at_limit = true;
            return false;
        }
        let mut rejection = describe(net, worst, round);
        rejection.statistic = statistic;
        rejection.critical = critical;
        let scale = self.delta0 / non_centrality(RELIABILITY_DELTA0.0, RELIABILITY_DELTA0.1);
        rejection.mdb *= scale;
        rejection.bnr *= scale;
        rejection.last_ray_image = reject(net, worst.observed);
        self.rejected.push(rejection);
        true
    }

    /// The rejected image points per object point, most first: `(point id, rejected rays,
    /// rays it had, whether it is a control point)` — a control point most of whose rays fail
    /// ([`SnoopReport::suspect_control`]) probably has wrong coordinates.
    pub fn by_point(&self, net: &Network) -> Vec<(u64, usize, usize, bool)> {
        let mut counts: Vec<(u64, usize, usize, bool)> = Vec::new();
        for r in self.rejected.iter().filter(|r| r.kind == "image point") {
            let Some(id) = r.point else { continue };
            match counts.iter_mut().find(|c| c.0 == id) {
                Some(c) => c.1 += 1,
                None => {
                    let index = net.points.iter().position(|p| p.id == id);
                    let left = index.map_or(0, |i| {
                        net.observations.iter().filter(|o| o.point == i).count()
                    });
                    let control = index.is_some_and(|i| net.points[i].kind.is_control());
                    counts.push((id, 1, left, control));
                }
            }
        }
        for c in &mut counts {
            c.2 += c.1;
        }
        counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        counts
    }

    /// Whether `rejected` of a control point's `rays` failing names its coordinates as the
    /// likely cause: at least 3 and at least half of them.
    pub fn suspect_control(rejected: usize, rays: usize) -> bool {
        rejected >= 3 && 2 * rejected >= rays
    }
}

/// The testable component with the largest |w| (ties: the first), priors excluded.
pub fn worst(reliability: &[ObservationReliability]) -> Option<&ObservationReliability> {
    reliability
        .iter()
        .filter(|r| r.observed != Observed::Prior && r.figures.w.is_finite())
        .fold(
            None,
            |best: Option<&ObservationReliability>, r| match best {
                Some(b) if b.figures.w.abs() >= r.figures.w.abs() => Some(b),
                _ => Some(r),
            },
        )
}

const XY: [&str; 2] = ["x", "y"];
const XYZ: [&str; 3] = ["X", "Y", "Z"];
const POSE: [&str; 6] = ["X", "Y", "Z", "roll", "pitch", "yaw"];

fn describe(net: &Network, r: &ObservationReliability, round: usize) -> Rejection {
    let k = r.figures.component;
    let (mut mdb, mut mdb_unit) = (r.figures.mdb, "m");
    let (kind, image, point, component) = match r.observed {
        Observed::ImagePoint(i) => {
            let o = &net.observations[i];
            let im = &net.images[o.image];
            mdb /= net.cameras[im.camera].pixel_mm[k.min(1)];
            mdb_unit = "px";
            (
                "image point",
                Some(im.name.clone()),
                Some(net.points[o.point].id),
                XY.get(k).copied().unwrap_or("?"),
            )
        }
        Observed::Control(p) => (
            "control point",
            None,
            Some(net.points[p].id),
            XYZ.get(k).copied().unwrap_or("?"),
        ),
        Observed::Distance(_) => ("distance", None, None, "length"),
        Observed::CentrePrior(c) => (
            "centre prior",
            Some(net.images[net.centre_priors[c].image].name.clone()),
            None,
            XYZ.get(k).copied().unwrap_or("?"),
        ),
        Observed::Ins(c) => {
            if k >= 3 {
                mdb = mdb.to_degrees();
                mdb_unit = "deg";
            }
            (
                "GPS/INS pose",
                Some(net.images[net.ins_observations[c].image].name.clone()),
                None,
                POSE.get(k).copied().unwrap_or("?"),
            )
        }
        Observed::Prior => ("prior", None, None, "?"),
    };
    Rejection {
        round,
        kind,
        image,
        point,
        component,
        w: r.figures.w,
        statistic: r.figures.w,
        critical: f64::NAN,
        redundancy: r.figures.redundancy,
        mdb,
        mdb_unit,
        bnr: r.figures.bnr,
        last_ray_image: None,
    }
}

/// A readable name of the observation of `r`: `image point 1002 in image `P1.JPG` (x)`.
pub fn label(net: &Network, r: &ObservationReliability) -> String {
    let d = describe(net, r, 0);
    let mut s = d.kind.to_string();
    if let Some(p) = d.point {
        s += &format!(" {p}");
    }
    if let Some(im) = &d.image {
        s += &format!(" in image `{im}`");
    }
    if let Observed::Distance(k) = r.observed {
        s += &format!(" {k}");
    }
    format!("{s} ({})", d.component)
}

/// Removes the observation from `net`; returns the image of a tie point's last ray removed
/// with it.
fn reject(net: &mut Network, observed: Observed) -> Option<String> {
    match observed {
        Observed::ImagePoint(i) => {
            let point = net.observations.remove(i).point;
            let rays: Vec<usize> = (0..net.observations.len())
                .filter(|&k| net.observations[k].point == point)
                .collect();
            let in_distance = net.distances.iter().any(|d| d.a == point || d.b == point);
            if rays.len() == 1 && net.points[point].kind == PointKind::Tie && !in_distance {
                let last = net.observations.remove(rays[0]);
                return Some(net.images[last.image].name.clone());
            }
            None
        }
        Observed::Control(p) => {
            net.points[p].kind = PointKind::Tie;
            None
        }
        Observed::Distance(k) => {
            net.distances.remove(k);
            None
        }
        Observed::CentrePrior(k) => {
            net.centre_priors.remove(k);
            None
        }
        Observed::Ins(k) => {
            net.ins_observations.remove(k);
            None
        }
        Observed::Prior => None,
    }
}
