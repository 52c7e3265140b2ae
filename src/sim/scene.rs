//! People moving through the scene: walkers with goals and an articulated
//! walking gait, advanced one frame at a time.
//!
//! Each person follows random waypoints inside the area, turning smoothly
//! and keeping away from the others and from the area's edges. At a waypoint
//! a person may stand a while (and turn round) or crouch, which lowers the
//! body and so the ground-truth height. The skeleton is posed in BODY_25
//! anatomy and then mapped to the requested convention.

use std::f64::consts::{PI, TAU};

use super::rng::Rng;
use super::{SimConfig, Truth};
use crate::model::skeleton::{place, Skeleton, TEMPLATE_HEIGHT};

/// Ground-truth half extents across the body, as in CMC's ground truth.
pub const HALF_WIDTH: f64 = 0.3;
/// Closest two body centres may come (metres): a bit more than a shoulder
/// width, so ellipsoids barely touch.
const MIN_SEPARATION: f64 = 0.55;
/// Range within which people steer away from each other.
const REPULSION_RANGE: f64 = 2.0;
/// Distance from the area edge within which people steer inwards.
const WALL_RANGE: f64 = 0.5;
/// Largest heading change while walking (rad/s).
const MAX_TURN_RATE: f64 = 2.5;
/// Acceleration and deceleration limit (m/s^2).
const MAX_ACCEL: f64 = 1.5;
/// A waypoint counts as reached within this distance.
const ARRIVE_DISTANCE: f64 = 0.4;
/// Give up on a waypoint after this long (someone may stand on it).
const WAYPOINT_PATIENCE: f64 = 20.0;
/// Length of one full gait cycle (two steps) for a 1.75 m person.
const STRIDE: f64 = 1.4;
/// Crouching takes this long to go down (and to come up).
const CROUCH_TIME: f64 = 0.6;

/// What a person is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Activity {
    /// Heading for the waypoint.
    Walk,
    /// Standing, slowly turning to `turn_to`.
    Stand { turn_to: f64 },
    /// Crouching down and back up.
    Crouch,
}

/// One simulated person.
#[derive(Debug, Clone)]
struct Walker {
    id: u64,
    pos: [f64; 2],
    heading: f64,
    speed: f64,
    preferred_speed: f64,
    /// Standing height in metres.
    height: f64,
    target: [f64; 2],
    activity: Activity,
    /// Seconds left in the current activity (or until giving up a waypoint).
    timer: f64,
    /// 0 = upright, 1 = fully crouched.
    crouch: f64,
    /// Distance walked: drives the gait phase.
    walked: f64,
}

/// All people in the scene.
#[derive(Debug, Clone)]
pub struct Scene {
    walkers: Vec<Walker>,
    /// `[x0, x1, y0, y1]` the centres must stay in.
    inner: [f64; 4],
    /// `[x0, x1, y0, y1]` waypoints are drawn from.
    goals: [f64; 4],
    dt: f64,
    /// Scale of the walking speeds and accelerations (1: walking).
    speed: f64,
    rng: Rng,
}

impl Scene {
    /// Places `cfg.people` people at random, well-separated positions.
    pub fn new(cfg: &SimConfig, rng: Rng) -> Scene {
        let inner = shrink(cfg.area, 0.3);
        let goals = shrink(cfg.area, 0.6);
        let mut scene = Scene {
            walkers: Vec::with_capacity(cfg.people),
            inner,
            goals,
            dt: 1.0 / cfg.fps,
            speed: cfg.speed,
            rng,
        };
        for i in 0..cfg.people {
            let pos = scene.free_spot();
            let w = scene.new_walker(i as u64 + 1, pos);
            scene.walkers.push(w);
        }
        scene
    }

    /// A random point in the inner area, away from everyone when possible
    /// (a crowded area simply starts crowded).
    fn free_spot(&mut self) -> [f64; 2] {
        let mut best = [0.0; 2];
        let mut best_gap = f64::NEG_INFINITY;
        for _ in 0..200 {
            let p = self.point_in(self.inner);
            let gap = self
                .walkers
                .iter()
                .map(|w| dist(w.pos, p))
                .fold(f64::INFINITY, f64::min);
            if gap > 1.0 {
                return p;
            }
            if gap > best_gap {
                best = p;
                best_gap = gap;
            }
        }
        best
    }

    fn new_walker(&mut self, id: u64, pos: [f64; 2]) -> Walker {
        let target = self.waypoint(pos);
        Walker {
            id,
            pos,
            heading: self.rng.range(-PI, PI),
            speed: 0.0,
            preferred_speed: self.rng.range(1.0, 1.5) * self.speed,
            height: self.rng.gauss(1.72, 0.07).clamp(1.55, 1.95),
            target,
            activity: Activity::Walk,
            timer: WAYPOINT_PATIENCE,
            crouch: 0.0,
            walked: self.rng.range(0.0, STRIDE),
        }
    }

    fn point_in(&mut self, r: [f64; 4]) -> [f64; 2] {
        [self.rng.range(r[0], r[1]), self.rng.range(r[2], r[3])]
    }

    /// A waypoint preferably a walk away from `from`, so people do not dither.
    fn waypoint(&mut self, from: [f64; 2]) -> [f64; 2] {
        let mut p = self.point_in(self.goals);
        for _ in 0..10 {
            if dist(p, from) > 1.5 {
                break;
            }
            p = self.point_in(self.goals);
        }
        p
    }

    /// Advances everybody by one frame.
    pub fn step(&mut self) {
        for i in 0..self.walkers.len() {
            self.decide(i);
            self.steer(i);
        }
        for w in &mut self.walkers {
            let (s, c) = w.heading.sin_cos();
            w.pos[0] += w.speed * self.dt * c;
            w.pos[1] += w.speed * self.dt * s;
            w.walked += w.speed * self.dt;
        }
        self.separate();
    }

    /// Activity changes: arriving, standing, crouching, giving up.
    fn decide(&mut self, i: usize) {
        let dt = self.dt;
        let w = &self.walkers[i];
        let (activity, pos, heading) = (w.activity, w.pos, w.heading);
        let arrived = dist(pos, w.target) < ARRIVE_DISTANCE;
        let timer = w.timer - dt;
        self.walkers[i].timer = timer;
        let next = match activity {
            Activity::Walk if arrived => {
                let r = self.rng.uniform();
                if r < 0.25 {
                    let turn_to = heading + self.rng.range(-PI, PI);
                    Some((Activity::Stand { turn_to }, self.rng.range(1.0, 5.0)))
                } else if r < 0.4 {
                    Some((Activity::Crouch, self.rng.range(1.5, 4.0)))
                } else {
                    Some((Activity::Walk, WAYPOINT_PATIENCE))
                }
            }
            Activity::Walk if timer <= 0.0 => Some((Activity::Walk, WAYPOINT_PATIENCE)),
            Activity::Stand { .. } if timer <= 0.0 => Some((Activity::Walk, WAYPOINT_PATIENCE)),
            Activity::Crouch if timer <= 0.0 && self.walkers[i].crouch <= 0.0 => {
                Some((Activity::Walk, WAYPOINT_PATIENCE))
            }
            _ => None,
        };
        if let Some((activity, timer)) = next {
            if activity == Activity::Walk {
                self.walkers[i].target = self.waypoint(pos);
            }
            let w = &mut self.walkers[i];
            w.activity = activity;
            w.timer = timer;
        }
    }

    /// Heading, speed and crouch for the coming frame.
    fn steer(&mut self, i: usize) {
        let dt = self.dt;
        let w = &self.walkers[i];
        let (goal_heading, goal_speed) = match w.activity {
            Activity::Walk => {
                let to = [w.target[0] - w.pos[0], w.target[1] - w.pos[1]];
                let n = norm(to).max(1e-9);
                let push = self.avoidance(i);
                let d = [to[0] / n + push[0], to[1] / n + push[1]];
                let h = d[1].atan2(d[0]);
                let misalign = wrap(h - w.heading).cos().max(0.0);
                let crowd = self.clearance_ahead(i);
                (h, w.preferred_speed * (0.3 + 0.7 * misalign) * crowd)
            }
            Activity::Stand { turn_to } => (turn_to, 0.0),
            Activity::Crouch => (w.heading, 0.0),
        };
        let crouch_goal = match w.activity {
            Activity::Crouch if w.timer > CROUCH_TIME => 1.0,
            _ => 0.0,
        };
        let turn_rate = match w.activity {
            Activity::Walk => MAX_TURN_RATE,
            _ => 1.5,
        };
        let w = &mut self.walkers[i];
        let dh = wrap(goal_heading - w.heading);
        w.heading = wrap(w.heading + dh.clamp(-turn_rate * dt, turn_rate * dt));
        let accel = MAX_ACCEL * self.speed;
        w.speed += (goal_speed - w.speed).clamp(-accel * dt, accel * dt);
        let rate = dt / CROUCH_TIME;
        w.crouch += (crouch_goal - w.crouch).clamp(-rate, rate);
    }

    /// Steering push away from other people and from the area's edges.
    fn avoidance(&self, i: usize) -> [f64; 2] {
        let me = self.walkers[i].pos;
        let mut push = [0.0; 2];
        for (j, other) in self.walkers.iter().enumerate() {
            let d = dist(me, other.pos);
            if j == i || !(1e-9..REPULSION_RANGE).contains(&d) {
                continue;
            }
            // Grows without bound as people close in, vanishes at the range.
            let k = 0.6 * (1.0 / d - 1.0 / REPULSION_RANGE);
            push[0] += k * (me[0] - other.pos[0]) / d;
            push[1] += k * (me[1] - other.pos[1]) / d;
        }
        let r = self.inner;
        let wall = |gap: f64| 2.0 * (1.0 - gap / WALL_RANGE).max(0.0);
        push[0] += wall(me[0] - r[0]) - wall(r[1] - me[0]);
        push[1] += wall(me[1] - r[2]) - wall(r[3] - me[1]);
        push
    }

    /// Speed factor in [0, 1]: slow down for someone close in front.
    fn clearance_ahead(&self, i: usize) -> f64 {
        let w = &self.walkers[i];
        let (s, c) = w.heading.sin_cos();
        let mut factor: f64 = 1.0;
        for (j, o) in self.walkers.iter().enumerate() {
            let d = [o.pos[0] - w.pos[0], o.pos[1] - w.pos[1]];
            let ahead = d[0] * c + d[1] * s;
            let dd = norm(d);
            if j != i && ahead > 0.3 * dd && dd < 1.2 {
                factor = factor.min(((dd - MIN_SEPARATION) / 0.65).clamp(0.0, 1.0));
            }
        }
        factor.max(0.15)
    }

    /// Pushes overlapping people apart and keeps everybody inside: the hard
    /// constraints that steering alone does not guarantee.
    fn separate(&mut self) {
        let n = self.walkers.len();
        for _ in 0..3 {
            for i in 0..n {
                for j in i + 1..n {
                    let (a, b) = (self.walkers[i].pos, self.walkers[j].pos);
                    let d = dist(a, b);
                    if d >= MIN_SEPARATION {
                        continue;
                    }
                    let u = if d > 1e-9 {
                        [(b[0] - a[0]) / d, (b[1] - a[1]) / d]
                    } else {
                        [1.0, 0.0]
                    };
                    let half = 0.5 * (MIN_SEPARATION - d);
                    self.walkers[i].pos = [a[0] - half * u[0], a[1] - half * u[1]];
                    self.walkers[j].pos = [b[0] + half * u[0], b[1] + half * u[1]];
                }
            }
            for w in &mut self.walkers {
                w.pos[0] = w.pos[0].clamp(self.inner[0], self.inner[1]);
                w.pos[1] = w.pos[1].clamp(self.inner[2], self.inner[3]);
            }
        }
    }

    /// Ground truth of everybody now, joints in `skeleton`'s convention
    /// (none without a skeleton).
    pub fn truths(&self, skeleton: Option<&Skeleton>) -> Vec<Truth> {
        self.walkers.iter().map(|w| truth(w, skeleton)).collect()
    }
}

/// Ground truth for one person.
fn truth(w: &Walker, skeleton: Option<&Skeleton>) -> Truth {
    let amplitude = (w.speed / 1.3).clamp(0.0, 1.0);
    let phase = TAU * w.walked / (STRIDE * w.height / TEMPLATE_HEIGHT);
    let pose = Pose::new(phase, amplitude, w.crouch);
    let scale = w.height / TEMPLATE_HEIGHT;
    let height = pose.top * scale;
    let joints = match skeleton {
        None => Vec::new(),
        Some(s) => match s.body25_indices() {
            Some(idx) => idx
                .iter()
                .map(|&k| place(&pose.joints[k], scale, w.pos, w.heading))
                .collect(),
            None => s.template_at(w.pos, w.heading, height),
        },
    };
    Truth {
        id: w.id,
        centre: [w.pos[0], w.pos[1], height / 2.0],
        half: [HALF_WIDTH, HALF_WIDTH, height / 2.0],
        joints,
    }
}

/// An articulated BODY_25 pose in the template's body frame (1.75 m person).
struct Pose {
    joints: [[f64; 3]; 25],
    /// Height of the top of the head.
    top: f64,
}

impl Pose {
    /// Gait at `phase` (radians; right leg forward at pi/2) with swing
    /// `amplitude` in [0, 1], and `crouch` in [0, 1].
    fn new(phase: f64, amplitude: f64, crouch: f64) -> Pose {
        let t = Skeleton::body25().template;
        let mut j = [[0.0; 3]; 25];
        j.copy_from_slice(&t);
        let swing = 0.4 * amplitude * phase.sin();
        // Knees bend while the leg swings forward (thigh angle increasing).
        let knee_r = 0.6 * amplitude * phase.cos().max(0.0) + 2.2 * crouch;
        let knee_l = 0.6 * amplitude * (-phase.cos()).max(0.0) + 2.2 * crouch;
        let thigh = 1.1 * crouch;
        leg(&mut j, &t, [9, 10, 11, 22, 23, 24], swing + thigh, knee_r);
        leg(&mut j, &t, [12, 13, 14, 19, 20, 21], -swing + thigh, knee_l);
        // Arms swing against the legs on the same side.
        let elbow = 0.35 * amplitude + 0.5 * crouch;
        arm(&mut j, &t, [2, 3, 4], -0.8 * swing + 0.3 * crouch, elbow);
        arm(&mut j, &t, [5, 6, 7], 0.8 * swing + 0.3 * crouch, elbow);
        let mut top = [0.0, 0.0, TEMPLATE_HEIGHT];
        lean(&mut j, &mut top, 0.5 * crouch);
        // Whichever foot is lowest stands on the floor.
        let lowest = j[11][2].min(j[14][2]) - t[11][2];
        for p in j.iter_mut() {
            p[2] -= lowest;
        }
        Pose {
            joints: j,
            top: top[2] - lowest,
        }
    }
}

/// Rotates the offset `v` in the sagittal (x-z) plane by `angle`: a
/// positive angle swings a hanging (downward) vector forward.
fn sagittal(v: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    [c * v[0] - s * v[2], v[1], s * v[0] + c * v[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Poses one leg `[hip, knee, ankle, toe, small toe, heel]`: thigh forward
/// by `thigh`, knee flexed by `knee` (shank swings back); the foot keeps its
/// shape relative to the ankle.
fn leg(j: &mut [[f64; 3]; 25], t: &[[f64; 3]], idx: [usize; 6], thigh: f64, knee: f64) {
    let [hip, kn, ank] = [idx[0], idx[1], idx[2]];
    j[kn] = add(t[hip], sagittal(sub(t[kn], t[hip]), thigh));
    j[ank] = add(j[kn], sagittal(sub(t[ank], t[kn]), thigh - knee));
    for &f in &idx[3..] {
        j[f] = add(j[ank], sub(t[f], t[ank]));
    }
}

/// Poses one arm `[shoulder, elbow, wrist]`: upper arm forward by `swing`,
/// forearm a further `elbow` forward.
fn arm(j: &mut [[f64; 3]; 25], t: &[[f64; 3]], idx: [usize; 3], swing: f64, elbow: f64) {
    let [sh, el, wr] = idx;
    j[el] = add(t[sh], sagittal(sub(t[el], t[sh]), swing));
    j[wr] = add(j[el], sagittal(sub(t[wr], t[el]), swing + elbow));
}

/// Leans the upper body (head, arms, neck) forward about the mid hip.
fn lean(j: &mut [[f64; 3]; 25], top: &mut [f64; 3], angle: f64) {
    let hip = j[8];
    // An upward vector tips forward under a negative angle.
    for k in [0, 1, 2, 3, 4, 5, 6, 7, 15, 16, 17, 18] {
        j[k] = add(hip, sagittal(sub(j[k], hip), -angle));
    }
    *top = add(hip, sagittal(sub(*top, hip), -angle));
}

/// `r` shrunk by `margin` on each side (never past its middle).
fn shrink(r: [f64; 4], margin: f64) -> [f64; 4] {
    let mx = margin.min(0.25 * (r[1] - r[0]));
    let my = margin.min(0.25 * (r[3] - r[2]));
    [r[0] + mx, r[1] - mx, r[2] + my, r[3] - my]
}

fn norm(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    norm([a[0] - b[0], a[1] - b[1]])
}

/// Angle wrapped to `(-pi, pi]`.
fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standing_pose_is_the_template() {
        let p = Pose::new(0.3, 0.0, 0.0);
        let t = Skeleton::body25().template;
        for (a, b) in p.joints.iter().zip(&t) {
            assert!(sub(*a, *b).iter().all(|v| v.abs() < 1e-12));
        }
        assert!((p.top - TEMPLATE_HEIGHT).abs() < 1e-12);
    }

    #[test]
    fn gait_keeps_limb_lengths_and_swings_legs() {
        let t = Skeleton::body25().template;
        let len = |j: &[[f64; 3]], a: usize, b: usize| norm3(sub(j[a], j[b]));
        let p = Pose::new(PI / 2.0, 1.0, 0.0);
        for &(a, b) in &[(9, 10), (10, 11), (2, 3), (3, 4), (12, 13)] {
            assert!((len(&p.joints, a, b) - len(&t, a, b)).abs() < 1e-9);
        }
        // Right leg forward, left leg back, right arm back.
        assert!(p.joints[11][0] > 0.15 && p.joints[14][0] < -0.15);
        assert!(p.joints[4][0] < t[4][0]);
        let floor = p.joints[11][2].min(p.joints[14][2]);
        assert!((floor - t[11][2]).abs() < 1e-9);
    }

    #[test]
    fn crouching_lowers_the_body() {
        let p = Pose::new(0.0, 0.0, 1.0);
        assert!(p.top < 1.4 && p.top > 0.9, "{}", p.top);
        assert!(p.joints[8][2] < 0.75);
    }

    #[test]
    fn wrap_stays_in_range() {
        for k in -20..20 {
            let a = wrap(k as f64 * 0.7);
            assert!(a > -PI - 1e-12 && a <= PI);
        }
    }

    fn norm3(v: [f64; 3]) -> f64 {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }
}
