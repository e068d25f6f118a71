//! The replay file's record: one scene, f32, little-endian, a fixed [`RECORD`] bytes, so
//! the image reads it with one semihosting call into a buffer on its stack. Written by
//! `tests/firmware_qemu.rs` from the shipped scenarios' closed loops and the searched scenes,
//! read back by the image and by the test's host planner alike (this one file, so the two
//! cannot disagree on the layout).
//!
//! Layout: `flags` u8 (bit 0: a fresh planner before this scene; bit 1: [`SOLVES`]; bits
//! 4..: the [`Group`]),
//! obstacles u8, lanes u8, target lane u8, curvature points u8, 3 bytes of padding, time ns
//! u64, ego `(s, v_s, d, v_d)`, lane width, curvature, target speed, the profile's distances
//! and curvatures ([`CURVATURE_POINTS`] each), the scenario's settings ([`SETTINGS`]: `ts`,
//! the host's length and width, the lateral `a_min` and `a_max`, the TTC and overlap
//! thresholds), then [`CAPACITY`] obstacles of `id` u32, length, width, `(s, v_s, d, v_d)`.

use rocmpc_core::{
    AxisState, CurvatureProfile, Dimensions, EgoState, Obstacle, Road, Scene, Settings, Target,
    CURVATURE_POINTS,
};

/// Obstacles a record holds: the counts harness's capacity.
pub const CAPACITY: usize = 8;
const OBSTACLE: usize = 4 + 6 * 4;
/// Offset of the settings fields.
const SETTINGS: usize = 8 + 8 + 4 * 4 + 3 * 4 + 2 * 4 * CURVATURE_POINTS;
const HEAD: usize = SETTINGS + 7 * 4;
/// Bytes per record.
pub const RECORD: usize = HEAD + CAPACITY * OBSTACLE;

/// Flag bit of a record whose scene's first two axis QPs the image also solves cold, each
/// timed on its own, before it plans the scene: the per-change cost of a solve on the image.
#[allow(dead_code)] // the image only reads it through `decode`
pub const SOLVES: u8 = 2;

/// What a replayed call is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// A step of a shipped scenario's closed loop: counted.
    Recorded,
    /// A step before a searched scene, which puts the planner in the state the search left
    /// it in: not counted.
    Prefix,
    /// A scene `cargo bench --bench search` kept: counted.
    Searched,
}

impl Group {
    /// The letter the image prints for it.
    pub fn letter(self) -> char {
        match self {
            Group::Recorded => 'r',
            Group::Prefix => 'p',
            Group::Searched => 's',
        }
    }
}

/// One decoded record: the scene's parts, the obstacles in `obstacles[..n]`.
pub struct Decoded {
    /// Plan it with a planner starting afresh.
    pub fresh: bool,
    /// What the call is for.
    pub group: Group,
    /// Solve the scene's first QPs cold before planning it ([`SOLVES`]).
    pub solves: bool,
    /// Obstacles in use.
    pub n: usize,
    /// The scene's fields.
    pub time_ns: u64,
    pub ego: EgoState<f32>,
    pub road: Road<f32>,
    pub target: Target<f32>,
    /// The planner settings of the scene's scenario.
    pub settings: Settings<f32>,
}

impl Decoded {
    /// The scene, over the obstacles it was decoded with.
    pub fn scene<'a>(&self, obstacles: &'a [Obstacle<f32>; CAPACITY]) -> Scene<'a, f32> {
        Scene {
            time_ns: self.time_ns,
            ego: self.ego,
            road: self.road,
            target: self.target,
            obstacles: obstacles.get(..self.n).unwrap_or(&[]),
        }
    }
}

fn u32_at(b: &[u8; RECORD], at: usize) -> u32 {
    let mut w = [0u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        w.copy_from_slice(s);
    }
    u32::from_le_bytes(w)
}

fn f32_at(b: &[u8; RECORD], at: usize) -> f32 {
    f32::from_bits(u32_at(b, at))
}

fn axis(b: &[u8; RECORD], at: usize) -> AxisState<f32> {
    AxisState {
        p: f32_at(b, at),
        v: f32_at(b, at + 4),
    }
}

/// The paper's settings with the fields a scenario may change (`host::sim::settings`)
/// read from the record. The rest, `heading_limit` among them, stay the paper's constants,
/// so the image's `tan(heading_limit)` folds at compile time and links no libm `tanf`.
fn settings(b: &[u8; RECORD]) -> Settings<f32> {
    let mut s = Settings::paper();
    s.ts = f32_at(b, SETTINGS);
    s.host = Dimensions {
        length: f32_at(b, SETTINGS + 4),
        width: f32_at(b, SETTINGS + 8),
    };
    s.lateral_limits.a_min = f32_at(b, SETTINGS + 12);
    s.lateral_limits.a_max = f32_at(b, SETTINGS + 16);
    s.decision.ttc_threshold = f32_at(b, SETTINGS + 20);
    s.decision.overlap_threshold = f32_at(b, SETTINGS + 24);
    s
}

/// The record `b`, its obstacles written to `obstacles`; `None` for an unknown group or more
/// obstacles than [`CAPACITY`].
pub fn decode(b: &[u8; RECORD], obstacles: &mut [Obstacle<f32>; CAPACITY]) -> Option<Decoded> {
    let group = match b[0] >> 4 {
        0 => Group::Recorded,
        1 => Group::Prefix,
        2 => Group::Searched,
        _ => return None,
    };
    let n = usize::from(b[1]);
    if n > CAPACITY {
        return None;
    }
    let mut time = [0u8; 8];
    time.copy_from_slice(&b[8..16]);
    let mut curvature_ahead = CurvatureProfile {
        len: b[4].min(CURVATURE_POINTS as u8),
        ..CurvatureProfile::default()
    };
    for i in 0..CURVATURE_POINTS {
        curvature_ahead.distance[i] = f32_at(b, 44 + 4 * i);
        curvature_ahead.curvature[i] = f32_at(b, 44 + 4 * (CURVATURE_POINTS + i));
    }
    for (j, o) in obstacles.iter_mut().enumerate() {
        let at = HEAD + j * OBSTACLE;
        *o = Obstacle {
            id: u32_at(b, at),
            size: Dimensions {
                length: f32_at(b, at + 4),
                width: f32_at(b, at + 8),
            },
            s: axis(b, at + 12),
            d: axis(b, at + 20),
        };
    }
    Some(Decoded {
        fresh: b[0] & 1 == 1,
        group,
        solves: b[0] & SOLVES != 0,
        n,
        time_ns: u64::from_le_bytes(time),
        ego: EgoState {
            s: axis(b, 16),
            d: axis(b, 24),
        },
        road: Road {
            lanes: b[2],
            lane_width: f32_at(b, 32),
            curvature: f32_at(b, 36),
            curvature_ahead,
        },
        target: Target {
            lane: b[3],
            speed: f32_at(b, 40),
        },
        settings: settings(b),
    })
}

/// The record of `scene` (at most [`CAPACITY`] obstacles) planned with `settings`, the
/// inverse of [`decode`] for settings that differ from the paper's only where a scenario may.
#[allow(dead_code)] // the image only reads
pub fn encode(
    fresh: bool,
    group: Group,
    scene: &Scene<'_, f32>,
    settings: &Settings<f32>,
) -> [u8; RECORD] {
    fn put_u32(b: &mut [u8; RECORD], at: usize, x: u32) {
        b[at..at + 4].copy_from_slice(&x.to_le_bytes());
    }
    fn put(b: &mut [u8; RECORD], at: usize, x: f32) {
        put_u32(b, at, x.to_bits());
    }
    let mut b = [0u8; RECORD];
    put(&mut b, 16, scene.ego.s.p);
    put(&mut b, 20, scene.ego.s.v);
    put(&mut b, 24, scene.ego.d.p);
    put(&mut b, 28, scene.ego.d.v);
    put(&mut b, 32, scene.road.lane_width);
    put(&mut b, 36, scene.road.curvature);
    put(&mut b, 40, scene.target.speed);
    let ahead = &scene.road.curvature_ahead;
    for i in 0..CURVATURE_POINTS {
        put(&mut b, 44 + 4 * i, ahead.distance[i]);
        put(&mut b, 44 + 4 * (CURVATURE_POINTS + i), ahead.curvature[i]);
    }
    for (i, x) in [
        settings.ts,
        settings.host.length,
        settings.host.width,
        settings.lateral_limits.a_min,
        settings.lateral_limits.a_max,
        settings.decision.ttc_threshold,
        settings.decision.overlap_threshold,
    ]
    .into_iter()
    .enumerate()
    {
        put(&mut b, SETTINGS + 4 * i, x);
    }
    for (j, o) in scene.obstacles.iter().take(CAPACITY).enumerate() {
        let at = HEAD + j * OBSTACLE;
        put_u32(&mut b, at, o.id);
        put(&mut b, at + 4, o.size.length);
        put(&mut b, at + 8, o.size.width);
        put(&mut b, at + 12, o.s.p);
        put(&mut b, at + 16, o.s.v);
        put(&mut b, at + 20, o.d.p);
        put(&mut b, at + 24, o.d.v);
    }
    let group = match group {
        Group::Recorded => 0u8,
        Group::Prefix => 1,
        Group::Searched => 2,
    };
    b[0] = (group << 4) | u8::from(fresh);
    b[1] = scene.obstacles.len().min(CAPACITY) as u8;
    b[2] = scene.road.lanes;
    b[3] = scene.target.lane;
    b[4] = ahead.len;
    b[8..16].copy_from_slice(&scene.time_ns.to_le_bytes());
    b
}
