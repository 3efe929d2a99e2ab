//! An instance: one playing copy of a program with its own parameters and random stream.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use crate::behavior::crossfader::CrossfaderState;
use crate::interp::Interpolator;
use crate::param::{ParamError, ParamSpec, Smoother};
use crate::program::{AlgorithmProgram, ParamId, Program};

use super::CONTROL_FRAMES;

#[derive(Debug, Clone)]
enum AlgorithmState {
    Crossfader(CrossfaderState),
}

#[derive(Debug, Clone)]
struct ParamState {
    name: std::sync::Arc<str>,
    spec: ParamSpec,
    smoother: Smoother,
}

/// One playing copy of a [`Program`].
///
/// [`process`](Self::process) and [`set_param`](Self::set_param) are real-time
/// safe: no allocation, locking, blocking or I/O. Output is the same whatever block
/// sizes `process` is called with: the instance renders whole control periods of
/// [`CONTROL_FRAMES`] and hands them out as asked; a parameter set between calls
/// takes effect at the next period boundary. Callers whose blocks are multiples of
/// [`CONTROL_FRAMES`] therefore see no added latency.
#[derive(Debug, Clone)]
pub struct Instance {
    params: Vec<ParamState>,
    values: Vec<f64>,
    state: AlgorithmState,
    interp: Interpolator,
    sample_rate: f64,
    /// Planar stereo: left in `[..CONTROL_FRAMES]`, right after.
    period: Vec<f32>,
    /// Frames of `period` already handed out.
    served: usize,
    clock: u64,
    seed: u64,
    rng: Pcg64Mcg,
}

impl Instance {
    pub(crate) fn new(program: &Program, seed: u64) -> Self {
        let rate = program.config().sample_rate;
        let tick = CONTROL_FRAMES as f64 / rate;
        let params: Vec<ParamState> = program
            .params()
            .iter()
            .map(|(name, spec)| ParamState {
                name: name.as_str().into(),
                spec: spec.clone(),
                smoother: Smoother::new(
                    spec.default,
                    spec.smoothing_ms * 1e-3,
                    tick,
                    spec.max - spec.min,
                ),
            })
            .collect();
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let state = match &program.algorithm {
            AlgorithmProgram::Crossfader(p) => {
                AlgorithmState::Crossfader(CrossfaderState::new(p.clone(), &mut rng))
            }
        };
        Self {
            values: params.iter().map(|p| p.spec.default).collect(),
            params,
            state,
            interp: program.interp,
            sample_rate: rate,
            period: vec![0.0; 2 * CONTROL_FRAMES],
            served: CONTROL_FRAMES,
            clock: 0,
            seed,
            rng,
        }
    }

    fn checked(&self, id: ParamId, value: f64) -> Result<f64, ParamError> {
        let p = &self.params[id.0];
        if value.is_finite() {
            Ok(p.spec.clamp(value))
        } else {
            Err(ParamError::NotFinite {
                name: p.name.clone(),
                value,
            })
        }
    }

    /// Set a parameter; it moves there smoothly (its smoothing time), from the next
    /// control period on. Out-of-range values are clamped.
    ///
    /// # Errors
    /// [`ParamError::NotFinite`] for NaN or infinite values (the parameter keeps its value).
    pub fn set_param(&mut self, id: ParamId, value: f64) -> Result<(), ParamError> {
        let v = self.checked(id, value)?;
        self.params[id.0].smoother.set_target(v);
        Ok(())
    }

    /// Set a parameter with no smoothing (for initial state, before rendering).
    ///
    /// # Errors
    /// As [`set_param`](Self::set_param).
    pub fn jump_param(&mut self, id: ParamId, value: f64) -> Result<(), ParamError> {
        let v = self.checked(id, value)?;
        self.params[id.0].smoother.jump(v);
        self.values[id.0] = v;
        Ok(())
    }

    /// The smoothed value of a parameter in the last rendered period.
    pub fn param(&self, id: ParamId) -> f64 {
        self.values[id.0]
    }

    /// Frames rendered so far.
    pub fn frames_rendered(&self) -> u64 {
        self.clock
    }

    /// The instance's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Output sample rate in Hz.
    pub fn sample_rate(&self) -> f64 {
        self.sample_rate
    }

    /// Back to the state of a new instance with the same seed (parameters keep their
    /// targets and jump to them), so what follows repeats the first render exactly.
    /// Real-time safe.
    pub fn reset(&mut self) {
        for (p, v) in self.params.iter_mut().zip(&mut self.values) {
            let t = p.smoother.target();
            p.smoother.jump(t);
            *v = t;
        }
        self.rng = Pcg64Mcg::seed_from_u64(self.seed);
        match &mut self.state {
            AlgorithmState::Crossfader(s) => s.reset(&mut self.rng),
        }
        self.served = CONTROL_FRAMES;
        self.clock = 0;
    }

    fn render_period(&mut self) {
        for (p, v) in self.params.iter_mut().zip(&mut self.values) {
            *v = p.smoother.tick();
        }
        self.period.fill(0.0);
        let (l, r) = self.period.split_at_mut(CONTROL_FRAMES);
        match &mut self.state {
            AlgorithmState::Crossfader(s) => s.render_period(&self.values, &self.interp, l, r),
        }
        self.served = 0;
    }

    /// Render interleaved stereo into `out` (overwriting it); `out.len() / 2` frames.
    /// Real-time safe.
    pub fn process(&mut self, out: &mut [f32]) {
        for frame in out.chunks_exact_mut(2) {
            if self.served == CONTROL_FRAMES {
                self.render_period();
            }
            frame[0] = self.period[self.served];
            frame[1] = self.period[CONTROL_FRAMES + self.served];
            self.served += 1;
            self.clock += 1;
        }
    }
}
