//! `new`: a commented behaviour from a folder of clips (or a skeleton), and a patch
//! from a model's defaults.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::names::{groups, relative, scan, Found};
use super::{check, AuthorError, FileKind};
use crate::behavior::AlgorithmKind;
use crate::synth::{Field, Model, ModelKind};

/// What to create.
#[derive(Debug, Clone)]
pub struct NewBehavior {
    /// The algorithm.
    pub algorithm: AlgorithmKind,
    /// The behaviour's name (and file stem).
    pub name: String,
    /// Where the file will be written (the bank is written relative to its folder).
    pub path: PathBuf,
    /// The folder of clips to build it from; `None` writes a commented skeleton.
    pub clips: Option<PathBuf>,
}

/// A TOML string literal.
fn q(s: &str) -> String {
    toml_edit::Value::from(s).to_string().trim().to_owned()
}

fn list(names: &[&Found]) -> String {
    let items: Vec<String> = names.iter().map(|f| q(&f.name)).collect();
    if items.len() <= 4 {
        return format!("[{}]", items.join(", "));
    }
    let mut s = String::from("[\n");
    for chunk in items.chunks(4) {
        let _ = writeln!(s, "  {},", chunk.join(", "));
    }
    s + "]"
}

fn num(v: f64) -> String {
    let s = format!("{v}");
    if s.contains(['.', 'e', 'i', 'N']) {
        s
    } else {
        s + ".0"
    }
}

/// The text of a new behaviour. With clips it is checked (parsed, validated and
/// compiled as the file at `spec.path`, whose folder must exist so that the bank
/// resolves) before it is returned; a skeleton is
/// checked to parse and validate only, since its clips do not exist yet.
///
/// # Errors
/// [`AuthorError::Io`] if the folder cannot be read, [`AuthorError::Edit`] if it
/// holds no usable WAV, [`AuthorError::Invalid`] if the result does not check.
pub fn new_behavior(spec: &NewBehavior) -> Result<String, AuthorError> {
    let dir = spec
        .path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let (bank, found) = match &spec.clips {
        Some(c) => (
            relative(dir, c).to_string_lossy().replace('\\', "/"),
            Some(scan(c)?),
        ),
        None => ("../samples".to_owned(), None),
    };
    let mut s = String::new();
    let what = match spec.algorithm {
        AlgorithmKind::Crossfader => "a crossfader: looped layers keyed on a parameter",
        AlgorithmKind::Burst => "a burst: a trigger spawns particles over a time envelope",
        AlgorithmKind::Flow => "a flow: particles arriving at random, forever",
        AlgorithmKind::Cycle => "a cycle: events at a rate, never the same clip twice",
    };
    let _ = writeln!(s, "# {}, {what}.", spec.name);
    match &spec.clips {
        Some(c) => {
            let _ = writeln!(
                s,
                "# Made by `animaudio new` from the clips in {}.",
                c.display()
            );
        }
        None => {
            let _ = writeln!(
                s,
                "# A skeleton: put your clips' names (file stems in the bank) where it says so."
            );
        }
    }
    let _ = writeln!(s, "#");
    let _ = writeln!(
        s,
        "# Check it:   animaudio validate {}",
        spec.path.display()
    );
    let listen = match spec.algorithm {
        AlgorithmKind::Burst => " --trigger 0.5",
        _ => "",
    };
    let _ = writeln!(
        s,
        "# Listen:     animaudio render {} -o {}.wav --seconds 5{listen}",
        spec.path.display(),
        spec.name
    );
    let _ = writeln!(
        s,
        "# Change it:  animaudio edit {} set PATH VALUE",
        spec.path.display()
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "name = {}", q(&spec.name));
    let _ = writeln!(s, "algorithm = \"{}\"", spec.algorithm.name());
    let _ = writeln!(
        s,
        "# The folder clips are named from, relative to this file."
    );
    let _ = writeln!(s, "bank = {}", q(&bank));
    let skeleton = [
        Found {
            name: "CLIP_01".into(),
            words: vec!["CLIP".into(), "01".into()],
            loop_frames: None,
        },
        Found {
            name: "CLIP_02".into(),
            words: vec!["CLIP".into(), "02".into()],
            loop_frames: None,
        },
    ];
    let found: &[Found] = found.as_deref().unwrap_or(&skeleton);
    match spec.algorithm {
        AlgorithmKind::Crossfader => crossfader(&mut s, found, spec.clips.is_none()),
        AlgorithmKind::Burst => burst(&mut s, found),
        AlgorithmKind::Flow => flow(&mut s, found),
        AlgorithmKind::Cycle => cycle(&mut s, found),
    }
    if spec.clips.is_some() {
        check(&s, &spec.path, FileKind::Behaviour)?;
    } else if let Err(e) = crate::behavior::Behavior::parse(&s, &spec.path) {
        return Err(AuthorError::Invalid(e.diagnostics()));
    }
    Ok(s)
}

fn crossfader(s: &mut String, found: &[Found], skeleton: bool) {
    // Layers: a trailing number is the key, the word before it the set.
    let mut layers: Vec<(&Found, f64, Option<String>)> = Vec::new();
    let mut skipped = Vec::new();
    for (i, f) in found.iter().enumerate() {
        match f.key() {
            Some((k, rest)) if k > 0.0 => {
                let set = (rest.len() >= 2).then(|| rest[rest.len() - 1].clone());
                layers.push((f, k, set));
            }
            _ if skeleton => layers.push((f, 1000.0 * (i + 1) as f64, None)),
            _ => skipped.push(f.name.clone()),
        }
    }
    if layers.is_empty() {
        // No keys in the names: every clip a layer, keyed 1, 2, 3 …
        skipped.clear();
        layers = found
            .iter()
            .enumerate()
            .map(|(i, f)| (f, (i + 1) as f64, None))
            .collect();
    }
    let mut sets: Vec<String> = layers.iter().filter_map(|l| l.2.clone()).collect();
    sets.sort();
    sets.dedup();
    if sets.len() < 2 {
        for l in &mut layers {
            l.2 = None;
        }
        sets.clear();
    } else {
        layers.retain(|l| {
            let keep = l.2.is_some();
            if !keep {
                skipped.push(l.0.name.clone());
            }
            keep
        });
    }
    // Two layers may not share a key within a set.
    let mut seen = Vec::new();
    layers.retain(|l| {
        let id = (l.2.clone(), l.1.to_bits());
        if seen.contains(&id) {
            skipped.push(l.0.name.clone());
            return false;
        }
        seen.push(id);
        true
    });
    layers.sort_by(|a, b| a.2.cmp(&b.2).then(a.1.total_cmp(&b.1)));
    let lo = layers.iter().map(|l| l.1).fold(f64::INFINITY, f64::min);
    let hi = layers.iter().map(|l| l.1).fold(0.0, f64::max);
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo / 2.0, lo * 2.0)
    };
    let enginey = found.iter().any(|f| {
        f.words
            .iter()
            .any(|w| ["engine", "motor", "rpm"].contains(&w.to_lowercase().as_str()))
    });
    let drive = if enginey { "rpm" } else { "intensity" };
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "# The driving parameter: the layers' keys are values of it (the numbers in\n\
         # the clip names). Between two keys both layers play, crossfaded."
    );
    let _ = writeln!(s, "[parameters.{drive}]");
    let _ = writeln!(
        s,
        "min = {}\nmax = {}\ndefault = {}",
        num(lo),
        num(hi),
        num(lo)
    );
    let _ = writeln!(
        s,
        "# Smoothing time constant of changes, ms.\nsmoothing_ms = 50.0"
    );
    let axis = if sets.is_empty() {
        None
    } else {
        let name = if sets.iter().all(|x| x == "on" || x == "off") {
            "load"
        } else {
            "mix"
        };
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "# The second axis: chooses between the sets ({}), from the word before\n\
             # the key in the clip names.",
            sets.join(", ")
        );
        let _ = writeln!(s, "[parameters.{name}]");
        let n = (sets.len() - 1) as f64;
        let _ = writeln!(
            s,
            "min = 0.0\nmax = {}\ndefault = {}\nsmoothing_ms = 120.0",
            num(n),
            num(n)
        );
        Some(name)
    };
    let _ = writeln!(s);
    let _ = writeln!(s, "[crossfader]");
    let _ = writeln!(s, "drive = {}", q(drive));
    let _ = writeln!(
        s,
        "# Crossfade law: auto (measures each pair's correlation), equal-power,\n\
         # equal-gain or curve (with law_curve).\nlaw = \"auto\""
    );
    let _ = writeln!(s, "# Pitch each layer by value / key, within rate_limits.");
    let _ = writeln!(s, "pitch_follow = true\nrate_limits = [0.25, 4.0]");
    let _ = writeln!(
        s,
        "# Align each layer to its neighbour (cross-correlation) when compiling."
    );
    let _ = writeln!(s, "align = true");
    let _ = writeln!(
        s,
        "# Bake a crossfade of this many ms into loop seams that click (0: none)."
    );
    let _ = writeln!(s, "loop_crossfade_ms = 0.0");
    let _ = writeln!(s, "gain_db = 0.0");
    if let Some(name) = axis {
        let _ = writeln!(s);
        let _ = writeln!(s, "[crossfader.second_axis]");
        let _ = writeln!(s, "parameter = {}", q(name));
        let keys: Vec<String> = sets
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let k = if name == "load" {
                    if n == "on" {
                        1.0
                    } else {
                        0.0
                    }
                } else {
                    i as f64
                };
                format!("{} = {}", toml_key(n), num(k))
            })
            .collect();
        let _ = writeln!(s, "sets = {{ {} }}", keys.join(", "));
        let _ = writeln!(s, "law = \"equal-power\"");
    }
    if !skipped.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "# Not used (no key in the name, or a key taken twice): {}",
            skipped.join(", ")
        );
    }
    for (f, key, set) in &layers {
        let _ = writeln!(s);
        let _ = writeln!(s, "[[crossfader.layer]]");
        if skeleton {
            let _ = writeln!(
                s,
                "# The clip, and the value of {drive} it was recorded at."
            );
        }
        let _ = writeln!(s, "clip = {}", q(&f.name));
        let _ = writeln!(s, "key = {}", num(*key));
        if let Some(set) = set {
            let _ = writeln!(s, "set = {}", q(set));
        }
        if let Some([a, b]) = f.loop_frames {
            let _ = writeln!(s, "# From the file's smpl chunk.\nloop = [{a}, {b}]");
        }
    }
}

fn toml_key(k: &str) -> String {
    toml_edit::Key::new(k).display_repr().into_owned()
}

fn pool(s: &mut String, table: &str, clips: &[&Found], comment: &str) {
    let _ = writeln!(s);
    let _ = writeln!(s, "# {comment}");
    let _ = writeln!(s, "[{table}]");
    let _ = writeln!(s, "clips = {}", list(clips));
    let _ = writeln!(
        s,
        "# Repeat avoidance: no-repeat, shuffle or avoid-last.\nchoice = \"no-repeat\""
    );
    let _ = writeln!(s, "# Ranges each particle draws from: [low, high].");
    let _ = writeln!(
        s,
        "gain_db = [-6.0, 0.0]\npitch_semitones = [-1.0, 1.0]\npan = [-0.5, 0.5]"
    );
}

fn burst(s: &mut String, found: &[Found]) {
    let mut g = groups(found);
    g.sort_by_key(|(_, v)| std::cmp::Reverse(v.len()));
    let _ = writeln!(s);
    let _ = writeln!(s, "[burst]");
    let _ = writeln!(
        s,
        "# The trigger; its intensity (0..1) drives count and duration."
    );
    let _ = writeln!(s, "trigger = \"hit\"");
    let _ = writeln!(s, "# Intensity → number of particles.");
    let _ = writeln!(s, "count = {{ from = [0.0, 1.0], to = [2.0, 12.0] }}");
    let _ = writeln!(s, "# Intensity → length of the time envelope, ms.");
    let _ = writeln!(
        s,
        "duration_ms = {{ from = [0.0, 1.0], to = [200.0, 800.0] }}"
    );
    let _ = writeln!(
        s,
        "attack_ms = 5.0\nenvelope = \"exponential\"\ngain_db = 0.0"
    );
    let _ = writeln!(
        s,
        "max_particles = 32\nsteal = \"quietest\"\nsteal_fade_ms = 5.0"
    );
    // A group named for a role takes it (`body_01.wav`, `glass_tail_02.wav`); the
    // largest other group is the particle pool, the next ones fill the roles left.
    fn named<'f>(
        g: &mut Vec<(String, Vec<&'f Found>)>,
        role: &str,
    ) -> Option<(String, Vec<&'f Found>)> {
        let at = g.iter().position(|(n, _)| {
            n.split(['_', '-', ' '])
                .any(|w| w.eq_ignore_ascii_case(role))
        })?;
        // Never the only group: the pool needs clips.
        (g.len() > 1).then(|| g.remove(at))
    }
    let mut body = named(&mut g, "body");
    let mut tail = named(&mut g, "tail");
    let particles = g.remove(0);
    let mut rest = g.into_iter();
    body = body.or_else(|| rest.next());
    tail = tail.or_else(|| rest.next());
    pool(
        s,
        "burst.pool",
        &particles.1,
        &format!("The particles: the {:?} clips.", particles.0),
    );
    if let Some((name, clips)) = &body {
        let what = "One particle at the start of each burst (the body)";
        pool(
            s,
            "burst.body",
            clips,
            &format!("{what}: the {name:?} clips."),
        );
    }
    if let Some((name, clips)) = &tail {
        let what = "One particle per burst, delayed (the tail)";
        pool(
            s,
            "burst.tail",
            clips,
            &format!("{what}: the {name:?} clips."),
        );
        let _ = writeln!(s, "delay_ms = 100.0");
    }
    let unused: Vec<String> = rest.map(|(n, _)| n).collect();
    if !unused.is_empty() {
        let _ = writeln!(s, "\n# Groups not used: {}", unused.join(", "));
    }
}

fn flow(s: &mut String, found: &[Found]) {
    let all: Vec<&Found> = found.iter().collect();
    let names: Vec<String> = groups(found).into_iter().map(|(n, _)| n).collect();
    let _ = writeln!(s);
    let _ = writeln!(s, "# How busy the scene is: drives the arrival rate.");
    let _ = writeln!(s, "[parameters.activity]");
    let _ = writeln!(
        s,
        "min = 0.0\nmax = 1.0\ndefault = 0.5\nsmoothing_ms = 1000.0"
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "[flow]");
    let _ = writeln!(
        s,
        "# Particles per second: a number, or a parameter through a curve."
    );
    let _ = writeln!(
        s,
        "rate = {{ parameter = \"activity\", curve = {{ from = [0.0, 1.0], to = [0.5, 6.0] }} }}"
    );
    let _ = writeln!(
        s,
        "gain_db = -3.0\nmax_particles = 16\nsteal = \"oldest\"\nsteal_fade_ms = 30.0"
    );
    pool(
        s,
        "flow.pool",
        &all,
        &format!("Every clip ({}).", names.join(", ")),
    );
    let _ = writeln!(s, "start_jitter_ms = [0.0, 40.0]");
}

fn cycle(s: &mut String, found: &[Found]) {
    let g = groups(found);
    let switch = g.len() > 1;
    let _ = writeln!(s);
    let _ = writeln!(s, "# Steps per second follow the speed (0: standing).");
    let _ = writeln!(s, "[parameters.speed]");
    let _ = writeln!(
        s,
        "min = 0.0\nmax = 4.0\ndefault = 1.4\nsmoothing_ms = 300.0"
    );
    if switch {
        let values: Vec<String> = g.iter().map(|(n, _)| q(n)).collect();
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "# A switch choosing the set, from the clip names: value i is the number i."
        );
        let _ = writeln!(s, "[parameters.surface]");
        let _ = writeln!(
            s,
            "min = 0.0\nmax = {}\ndefault = 0.0\nvalues = [{}]",
            num((g.len() - 1) as f64),
            values.join(", ")
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "[cycle]");
    let _ = writeln!(
        s,
        "# Events per second: a number, or a parameter through a curve."
    );
    let _ = writeln!(
        s,
        "rate = {{ parameter = \"speed\", curve = {{ from = [0.0, 4.0], to = [0.0, 3.2] }} }}"
    );
    let _ = writeln!(s, "# The trigger that fires one event.\nstep = \"step\"");
    if switch {
        let _ = writeln!(s, "switch = \"surface\"");
    }
    let _ = writeln!(
        s,
        "gain_db = 0.0\nmax_particles = 8\nsteal = \"oldest\"\nsteal_fade_ms = 20.0"
    );
    for (name, clips) in &g {
        let _ = writeln!(s);
        let _ = writeln!(s, "[[cycle.set]]");
        if switch {
            let _ = writeln!(s, "value = {}", q(name));
        }
        // Four clips or more: two sides (left foot, right foot) taking turns.
        let sides: Vec<(&[&Found], &str)> = if clips.len() >= 4 {
            let (l, r) = clips.split_at(clips.len() / 2);
            vec![(l, "[-0.2, -0.05]"), (r, "[0.05, 0.2]")]
        } else {
            vec![(&clips[..], "[-0.2, 0.2]")]
        };
        let _ = writeln!(
            s,
            "# The sides take turns, event by event (left, right, left …)."
        );
        for (side, pan) in sides {
            let _ = writeln!(s, "[[cycle.set.side]]");
            let _ = writeln!(s, "clips = {}", list(side));
            let _ = writeln!(
                s,
                "gain_db = [-3.0, 0.0]\npitch_semitones = [-1.0, 1.0]\npan = {pan}"
            );
            let _ = writeln!(s, "start_jitter_ms = [0.0, 15.0]");
        }
    }
}

/// Every model, as a patch names it.
pub(crate) const MODELS: &[(&str, ModelKind)] = &[
    ("modal", ModelKind::Modal),
    ("string", ModelKind::String),
    ("mass-spring", ModelKind::MassSpring),
    ("stochastic", ModelKind::Stochastic),
    ("friction", ModelKind::Friction),
    ("wind", ModelKind::Wind),
    ("combustion", ModelKind::Combustion),
    ("blast", ModelKind::Blast),
    ("bird", ModelKind::Bird),
];

/// The default settings of `model`, as its patch table, and its fields.
pub(crate) fn defaults(model: ModelKind) -> (toml::Table, Vec<Field>) {
    use crate::synth::{
        bird, blast, combustion, friction, mass_spring, modal, stochastic, string, wind,
    };
    fn of<M: Model + serde::Serialize + Default>() -> (toml::Table, Vec<Field>) {
        let m = M::default();
        (toml::Table::try_from(&m).unwrap_or_default(), m.fields())
    }
    match model {
        ModelKind::Modal => of::<modal::Settings>(),
        ModelKind::String => of::<string::Settings>(),
        ModelKind::MassSpring => of::<mass_spring::Settings>(),
        ModelKind::Stochastic => of::<stochastic::Settings>(),
        ModelKind::Friction => of::<friction::Settings>(),
        ModelKind::Wind => of::<wind::Settings>(),
        ModelKind::Combustion => of::<combustion::Settings>(),
        ModelKind::Blast => of::<blast::Settings>(),
        ModelKind::Bird => of::<bird::Settings>(),
    }
}

/// The text of a new patch for `model` (its name as a patch writes it: `modal`,
/// `mass-spring` …): the model's defaults, each number commented with what it
/// does, its unit and range. Checked before it is returned.
///
/// # Errors
/// [`AuthorError::Edit`] for an unknown model, [`AuthorError::Invalid`] if the
/// result does not check.
pub fn new_patch(model: &str, name: &str, path: &Path) -> Result<String, AuthorError> {
    let kind = MODELS
        .iter()
        .find(|(n, _)| *n == model)
        .map(|(_, k)| *k)
        .ok_or_else(|| {
            let names: Vec<&str> = MODELS.iter().map(|(n, _)| *n).collect();
            AuthorError::Edit(format!("no model {model:?} (models: {})", names.join(", ")))
        })?;
    let (table, fields) = defaults(kind);
    let mut body = toml::Table::new();
    body.insert(kind.table().to_owned(), toml::Value::Table(table));
    let text = toml::to_string(&body).map_err(|e| AuthorError::Edit(e.to_string()))?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| AuthorError::Edit(e.to_string()))?;
    if let Some(t) = doc
        .get_mut(kind.table())
        .and_then(|t| t.as_table_like_mut())
    {
        annotate(t, "", &fields);
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# {name}: a {kind} patch, its model's defaults to start from."
    );
    let _ = writeln!(
        s,
        "# Render it:  animaudio synth {} -o {name}.wav",
        path.display()
    );
    let _ = writeln!(s, "# Describe:   animaudio inspect {}", path.display());
    let _ = writeln!(s);
    let _ = writeln!(s, "model = {}", q(model));
    let _ = writeln!(s, "name = {}", q(name));
    let _ = writeln!(
        s,
        "# Variations rendered (clip_01 … clip_NN), drawn from [vary] under seed."
    );
    let _ = writeln!(s, "variations = 4\nseed = 0");
    let _ = writeln!(s, "# Length of each take, s.\nseconds = 1.0");
    let _ = writeln!(s, "# draft, game or reference.\nquality = \"game\"");
    let _ = writeln!(
        s,
        "# Loudest sample of each variation, dBFS.\npeak_db = -3.0"
    );
    let _ = writeln!(s);
    s += &doc.to_string();
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "# Settings that differ per variation: setting path → [low, high].\n[vary]"
    );
    check(&s, path, FileKind::Patch)?;
    Ok(s)
}

fn annotate(t: &mut dyn toml_edit::TableLike, at: &str, fields: &[Field]) {
    let keys: Vec<String> = t.iter().map(|(k, _)| k.to_owned()).collect();
    for k in keys {
        let path = if at.is_empty() {
            k.clone()
        } else {
            format!("{at}.{k}")
        };
        if let Some(sub) = t.get_mut(&k).and_then(|i| i.as_table_like_mut()) {
            annotate(sub, &path, fields);
            continue;
        }
        if let (Some(f), Some(mut key)) = (fields.iter().find(|f| f.name == path), t.key_mut(&k)) {
            let unit = if f.unit.is_empty() {
                String::new()
            } else {
                format!(" {}", f.unit)
            };
            key.leaf_decor_mut()
                .set_prefix(format!("# {} ({}..={}{unit})\n", f.about, f.min, f.max));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skeletons_parse_and_validate() {
        for algorithm in [
            AlgorithmKind::Crossfader,
            AlgorithmKind::Burst,
            AlgorithmKind::Flow,
            AlgorithmKind::Cycle,
        ] {
            let spec = NewBehavior {
                algorithm,
                name: "x".into(),
                path: "behaviors/x.toml".into(),
                clips: None,
            };
            let text = new_behavior(&spec).unwrap_or_else(|e| panic!("{algorithm}: {e}"));
            assert!(text.contains("# "), "commented");
        }
    }

    #[test]
    fn every_model_has_a_patch_that_checks() {
        for m in [
            "modal",
            "string",
            "mass-spring",
            "stochastic",
            "friction",
            "wind",
            "combustion",
            "blast",
            "bird",
        ] {
            let text = new_patch(m, "p", Path::new("samples/synth/p.toml"))
                .unwrap_or_else(|e| panic!("{m}: {e}"));
            assert!(text.contains(&format!("model = \"{m}\"")));
        }
        assert!(new_patch("modul", "p", Path::new("p.toml")).is_err());
    }
}
