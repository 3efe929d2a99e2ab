//! Voice management on the audio side: the state kept per playing instance, gain
//! ramps, and the choice of which instances are rendered (real) and which are
//! virtual (over the voice cap, or inaudible).
//!
//! A virtual instance is not rendered at all: it is skipped forward, cheaply, at
//! each choice (`Instance::skip`): its clock keeps counting, its parameters move,
//! a crossfader's shared clock turns, so that when it becomes real it resumes in
//! place. Between choices it costs nothing.

use crate::program::{ParamId, TriggerId};
use crate::render::Instance;

use super::event::InstanceHandle;

/// Below this linear gain (−80 dB: the product of the instance's gain, its fade and
/// the master gain) an instance is inaudible and becomes virtual whatever the cap.
pub const AUDIBLE_GAIN: f32 = 1e-4;

/// A linear ramp per frame. Its value after `d` frames of a `frames`-frame ramp is
/// computed afresh from the integer `d` (`from + step·d` in f64, rounded once to
/// f32), never accumulated: so the gain at every frame depends only on how many
/// frames have passed since the ramp was set, not on how the caller's blocks split
/// them (ARCHITECTURE.md, "Block-size independence"). A settled ramp stays exactly
/// at its value (so a gain of 1 multiplies by exactly 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ramp {
    /// The value now (after `done` frames).
    pub(crate) value: f32,
    pub(crate) target: f32,
    /// Where the ramp started, and its change per frame, in f64.
    from: f64,
    step: f64,
    /// Frames of the ramp, and frames of it passed (`done < frames` while moving).
    frames: u64,
    done: u64,
}

impl Ramp {
    pub(crate) fn new(value: f32) -> Self {
        Self {
            value,
            target: value,
            from: f64::from(value),
            step: 0.0,
            frames: 0,
            done: 0,
        }
    }

    /// Move to `target` over `frames` frames (0: at once), from where it is now.
    pub(crate) fn set(&mut self, target: f32, frames: u64) {
        self.target = target;
        self.done = 0;
        if frames == 0 {
            self.value = target;
            self.frames = 0;
        } else {
            self.from = f64::from(self.value);
            self.step = (f64::from(target) - self.from) / frames as f64;
            self.frames = frames;
        }
    }

    /// The value `k` frames from now (not moving it): `target` once the ramp ends.
    #[inline]
    pub(crate) fn ahead(&self, k: u64) -> f32 {
        let d = self.done + k;
        if d >= self.frames {
            self.target
        } else {
            (self.from + self.step * d as f64) as f32
        }
    }

    /// Advance `n` frames.
    pub(crate) fn advance(&mut self, n: u64) {
        if !self.is_moving() {
            return;
        }
        self.value = self.ahead(n);
        self.done = (self.done + n).min(self.frames);
        if self.done == self.frames {
            self.frames = 0;
            self.done = 0;
        }
    }

    /// Whether it is moving.
    pub(crate) fn is_moving(&self) -> bool {
        self.frames > 0
    }

    /// The larger of where it is and where it goes.
    pub(crate) fn reach(&self) -> f32 {
        self.value.max(self.target)
    }
}

/// A parameter moving linearly from one value to another over a number of frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ParamRamp {
    pub(crate) from: f64,
    pub(crate) to: f64,
    pub(crate) start: u64,
    pub(crate) frames: u64,
    pub(crate) active: bool,
}

/// How a stopping instance ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Stopping {
    /// Fading to zero; finished when the fade ends.
    Fading,
    /// Playing out its tail until it finishes or the deadline passes.
    Tail { deadline: u64 },
}

/// Everything the audio side keeps per instance. Built (and allocated) on the
/// control side, moved to the audio side in a `Box`, and moved back to be dropped.
#[derive(Debug)]
pub(crate) struct Playing {
    pub(crate) handle: InstanceHandle,
    pub(crate) instance: Instance,
    pub(crate) priority: u8,
    /// The hold trigger a tail releases (a cycle's).
    pub(crate) hold: Option<TriggerId>,
    /// Crossfaders and flows never finish by themselves.
    pub(crate) never_finishes: bool,
    /// Renderer frame of the instance's frame 0.
    pub(crate) start: u64,
    /// Virtual frames not yet skipped by the instance (less than a control period
    /// once caught up).
    pub(crate) skip_debt: u64,
    pub(crate) gain: Ramp,
    pub(crate) env: Ramp,
    pub(crate) stopping: Option<Stopping>,
    /// Last value set per parameter, and any ramp in progress.
    pub(crate) targets: Vec<f64>,
    pub(crate) ramps: Vec<ParamRamp>,
    pub(crate) ramping: usize,
    /// Held peak of the last rendered output (before gains): how loud it is.
    pub(crate) level: f32,
    pub(crate) is_virtual: bool,
    /// A trigger arrived: rank it as loud until it has been rendered.
    pub(crate) woke: bool,
    /// Finished, waiting for room on the return ring.
    pub(crate) dead: bool,
}

impl Playing {
    /// Loudest gain the instance may have over the coming block (gain × fade).
    pub(crate) fn control_gain(&self) -> f32 {
        self.gain.reach() * self.env.reach()
    }

    /// Audibility used to rank instances of equal priority.
    pub(crate) fn score(&self, master: f32) -> f32 {
        let level = if self.woke { 1.0 } else { self.level.max(1e-6) };
        self.control_gain() * master * level
    }

    /// Apply parameter ramps for renderer frame `now` (the start of a period).
    pub(crate) fn apply_ramps(&mut self, now: u64) {
        if self.ramping == 0 {
            return;
        }
        for (i, r) in self.ramps.iter_mut().enumerate().filter(|(_, r)| r.active) {
            let t = ((now.saturating_sub(r.start)) as f64 / r.frames as f64).min(1.0);
            let v = r.from + (r.to - r.from) * t;
            // Values were checked on the control side: this cannot fail.
            let _ = self.instance.set_param(ParamId(i), v);
            if t >= 1.0 {
                r.active = false;
                self.ramping -= 1;
            }
        }
    }
}

/// Decide which instances are real this block: those audible, best first by
/// priority then audibility, up to `cap`; the others are virtual. `real` and `virt`
/// are scratch lists with capacity for every slot (they never grow). Calls
/// `changed(handle, now_virtual)` on every change.
pub(crate) fn choose(
    slots: &mut [Option<Box<Playing>>],
    real: &mut Vec<u32>,
    virt: &mut Vec<u32>,
    cap: usize,
    master: f32,
    mut changed: impl FnMut(InstanceHandle, bool),
) {
    real.clear();
    virt.clear();
    for (i, s) in slots.iter_mut().enumerate() {
        let Some(p) = s else { continue };
        if p.dead {
            continue;
        }
        if p.control_gain() * master < AUDIBLE_GAIN {
            virt.push(i as u32);
        } else {
            real.push(i as u32);
        }
    }
    if real.len() > cap {
        let key = |i: &u32| {
            let p = slots[*i as usize]
                .as_ref()
                .expect("listed slots are occupied");
            (p.priority, p.score(master))
        };
        real.select_nth_unstable_by(cap, |a, b| {
            let (pa, sa) = key(a);
            let (pb, sb) = key(b);
            pb.cmp(&pa).then(sb.total_cmp(&sa))
        });
        virt.extend_from_slice(&real[cap..]);
        real.truncate(cap);
    }
    for (list, want_virtual) in [(&*real, false), (&*virt, true)] {
        for &i in list {
            let p = slots[i as usize]
                .as_mut()
                .expect("listed slots are occupied");
            if p.is_virtual != want_virtual {
                p.is_virtual = want_virtual;
                changed(p.handle, want_virtual);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_reaches_its_target_exactly_and_stays() {
        let mut r = Ramp::new(1.0);
        r.advance(100);
        assert_eq!(r.value, 1.0);
        r.set(0.0, 240);
        r.advance(120);
        assert!((r.value - 0.5).abs() < 1e-6);
        r.advance(1000);
        assert_eq!(r.value, 0.0);
        assert!(!r.is_moving());
    }
}
