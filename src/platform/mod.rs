//! Platforms: the export targets. A [`Platform`] profile says at what rate and with
//! how many channels clips ship, which codec one-shots and loops use, how much sound
//! memory there is (and how much of it the game keeps for itself), how clips are
//! aligned and in which byte order the bundle is written, per-behaviour or per-bank
//! overrides, and how to degrade when the clips do not fit.
//!
//! Five profiles are built in ([`Platform::builtin`]: `pc`, `ps2`, `xbox`,
//! `gamecube`, `mobile`); more are TOML files (`platforms/*.toml`, read with
//! [`Platform::load`]) with the same fields, validated with the file, line and field
//! of every problem.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::codec::Codec;
use crate::diagnostic::{Diagnostic, FieldPath, Report};

/// Names of the built-in profiles, in the order `--platform all` exports them.
pub const BUILTIN: &[&str] = &["pc", "ps2", "xbox", "gamecube", "mobile"];

/// Lowest rate a profile, an override or a degradation may ask for, in Hz.
pub const MIN_RATE: u32 = 8_000;
/// Highest rate a profile may ask for, in Hz.
pub const MAX_RATE: u32 = 192_000;
/// Largest memory budget a profile may declare: 4 GiB.
pub const MAX_BUDGET: u64 = 1 << 32;
/// Largest clip alignment in bytes (a power of two).
pub const MAX_ALIGNMENT: u32 = 4096;
/// Most overrides one profile may hold.
pub const MAX_OVERRIDES: usize = 1024;

/// Byte order of a bundle's integers and of PCM16 payloads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum ByteOrder {
    /// Least significant byte first (x86, ARM, the PS2's EE, the Xbox).
    Little,
    /// Most significant byte first (the GameCube's PowerPC).
    Big,
}

/// One way to make clips smaller when a platform's budget overflows, tried in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum Degrade {
    /// Halve the rate of every clip (not below `min_rate`), as often as needed.
    Rate,
    /// Mix stereo clips down to mono.
    Mono,
}

/// A lower rate, fewer channels or another codec for one behaviour or one bank.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Override {
    /// Clip rate in Hz for this behaviour's (or bank's) clips.
    pub rate: Option<u32>,
    /// Channels (1 or 2) for its clips.
    pub channels: Option<u16>,
    /// Codec for its one-shots.
    #[cfg_attr(feature = "schema", schemars(with = "Option<String>"))]
    pub one_shot_codec: Option<Codec>,
    /// Codec for its loops.
    #[cfg_attr(feature = "schema", schemars(with = "Option<String>"))]
    pub loop_codec: Option<Codec>,
}

/// An export target: what a platform's sound hardware plays and holds.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Platform {
    /// Name (`ps2`); defaults to the file stem.
    #[serde(default)]
    pub name: String,
    /// Mix rate in Hz: behaviours are compiled for it and clips are resampled to it
    /// (unless an override or a degradation lowers a clip's rate).
    pub rate: u32,
    /// Most channels a clip keeps (1 or 2); stereo clips are mixed down on mono
    /// platforms.
    pub channels: u16,
    /// Codec of clips that play once (particles).
    #[cfg_attr(feature = "schema", schemars(with = "String"))]
    pub one_shot_codec: Codec,
    /// Codec of looped clips (crossfader layers).
    #[cfg_attr(feature = "schema", schemars(with = "String"))]
    pub loop_codec: Codec,
    /// Sound memory in bytes (the PS2's SPU has 2 MiB).
    pub budget_bytes: u64,
    /// Bytes of the budget the game keeps for itself (streaming buffers, reverb work
    /// area); clips must fit in `budget_bytes - reserved_bytes`.
    #[serde(default)]
    pub reserved_bytes: u64,
    /// Each clip's data starts at a multiple of this many bytes (a power of two);
    /// clips are padded to it, and the padding counts against the budget.
    #[serde(default = "one")]
    pub alignment: u32,
    /// Byte order of the bundle.
    #[serde(default = "little")]
    pub byte_order: ByteOrder,
    /// How to make clips fit when they overflow the budget, tried in order. Empty:
    /// an overflow fails the export.
    #[serde(default)]
    pub degrade: Vec<Degrade>,
    /// Lowest rate `degrade = ["rate"]` may go down to, in Hz.
    #[serde(default = "min_rate")]
    pub min_rate: u32,
    /// Overrides by behaviour name or bank directory name (`[overrides.rain]`); a
    /// behaviour's own entry wins over its bank's.
    #[serde(default)]
    pub overrides: BTreeMap<String, Override>,
}

fn one() -> u32 {
    1
}
fn little() -> ByteOrder {
    ByteOrder::Little
}
fn min_rate() -> u32 {
    11_025
}

/// A profile that could not be found, read or parsed, or does not validate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlatformError {
    /// Neither a built-in profile nor a file under the profile directory.
    #[error("unknown platform {name:?}: the built-in ones are {}, and {} has no {name}.toml", BUILTIN.join(", "), dir.display())]
    Unknown {
        /// The name asked for.
        name: String,
        /// Where profile files were looked for.
        dir: PathBuf,
    },
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file has problems; each names the file, line and field.
    #[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n"))]
    Invalid(Vec<Diagnostic>),
}

/// The settings one clip is exported with, after overrides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClipTarget {
    /// Clip rate in Hz.
    pub rate: u32,
    /// Channels (1 or 2).
    pub channels: u16,
    /// Codec.
    pub codec: Codec,
}

impl Platform {
    /// One of the built-in profiles, by name.
    pub fn builtin(name: &str) -> Option<Self> {
        let text = match name {
            "pc" => include_str!("../../platforms/pc.toml"),
            "ps2" => include_str!("../../platforms/ps2.toml"),
            "xbox" => include_str!("../../platforms/xbox.toml"),
            "gamecube" => include_str!("../../platforms/gamecube.toml"),
            "mobile" => include_str!("../../platforms/mobile.toml"),
            _ => return None,
        };
        let path = PathBuf::from(format!("<built-in {name}>"));
        Some(Self::parse(text, &path).expect("built-in profiles validate (a test says so)"))
    }

    /// A profile by name: `dir/NAME.toml` if that file exists, else the built-in one.
    ///
    /// # Errors
    /// [`PlatformError`]: unknown name, unreadable or invalid file.
    pub fn find(name: &str, dir: &Path) -> Result<Self, PlatformError> {
        let path = dir.join(format!("{name}.toml"));
        if crate::clip::Bank::is_inside(name) && path.is_file() {
            return Self::load(&path);
        }
        Self::builtin(name).ok_or_else(|| PlatformError::Unknown {
            name: name.to_owned(),
            dir: dir.to_owned(),
        })
    }

    /// Every profile `--platform all` exports: the built-in ones (or the files that
    /// replace them) and then every other `dir/*.toml`, sorted by name.
    ///
    /// # Errors
    /// [`PlatformError`] for the first profile file that does not load.
    pub fn all(dir: &Path) -> Result<Vec<Self>, PlatformError> {
        let mut names: Vec<String> = BUILTIN.iter().map(|s| (*s).to_owned()).collect();
        let mut extra = Vec::new();
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.filter_map(Result::ok) {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "toml") {
                    if let Some(stem) = p.file_stem().and_then(|s| s.to_str()) {
                        if !names.iter().any(|n| n == stem) {
                            extra.push(stem.to_owned());
                        }
                    }
                }
            }
        }
        extra.sort();
        names.extend(extra);
        names.iter().map(|n| Self::find(n, dir)).collect()
    }

    /// Read and validate a profile file.
    ///
    /// # Errors
    /// [`PlatformError::Read`] or [`PlatformError::Invalid`].
    pub fn load(path: &Path) -> Result<Self, PlatformError> {
        let text = crate::diagnostic::read_source(path).map_err(|source| PlatformError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parse and validate profile text; `path` names it in diagnostics.
    ///
    /// # Errors
    /// [`PlatformError::Invalid`] with every problem found.
    pub fn parse(text: &str, path: &Path) -> Result<Self, PlatformError> {
        let mut report = Report::new(path, text);
        let Some(mut p) = report.parse::<Platform>() else {
            return Err(PlatformError::Invalid(report.diagnostics));
        };
        if p.name.is_empty() {
            p.name = path
                .file_stem()
                .map_or_else(|| "platform".into(), |s| s.to_string_lossy().into_owned());
            // `<built-in pc>` has no useful stem.
            if let Some(n) = p.name.strip_prefix("<built-in ") {
                p.name = n.trim_end_matches('>').to_owned();
            }
        }
        p.validate(&mut report);
        report.finish(p).map_err(PlatformError::Invalid)
    }

    fn validate(&self, r: &mut Report<'_>) {
        let rate = |r: &mut Report<'_>, at: FieldPath, v: u32| {
            if !(MIN_RATE..=MAX_RATE).contains(&v) {
                r.error(&at, format!("{v} Hz is outside {MIN_RATE}..={MAX_RATE}"));
            }
        };
        let channels = |r: &mut Report<'_>, at: FieldPath, v: u16| {
            if !(1..=2).contains(&v) {
                r.error(&at, format!("{v} channels: a clip has 1 or 2"));
            }
        };
        if !crate::clip::Bank::is_inside(&self.name) || self.name.contains('/') {
            r.error(
                &FieldPath::key("name"),
                format!("{:?} cannot name an output folder", self.name),
            );
        }
        rate(r, FieldPath::key("rate"), self.rate);
        rate(r, FieldPath::key("min_rate"), self.min_rate);
        channels(r, FieldPath::key("channels"), self.channels);
        if self.budget_bytes == 0 || self.budget_bytes > MAX_BUDGET {
            r.error(
                &FieldPath::key("budget_bytes"),
                format!("{} bytes is outside 1..={MAX_BUDGET}", self.budget_bytes),
            );
        }
        if self.reserved_bytes >= self.budget_bytes {
            r.error(
                &FieldPath::key("reserved_bytes"),
                format!(
                    "{} bytes reserved leaves nothing of the {}-byte budget",
                    self.reserved_bytes, self.budget_bytes
                ),
            );
        }
        if !self.alignment.is_power_of_two() || self.alignment > MAX_ALIGNMENT {
            r.error(
                &FieldPath::key("alignment"),
                format!(
                    "{} is not a power of two up to {MAX_ALIGNMENT}",
                    self.alignment
                ),
            );
        }
        if self.overrides.len() > MAX_OVERRIDES {
            r.error(
                &FieldPath::key("overrides"),
                format!(
                    "{} overrides; a profile may hold {MAX_OVERRIDES}",
                    self.overrides.len()
                ),
            );
        }
        for (name, o) in &self.overrides {
            let at = FieldPath::key("overrides").k(name);
            if let Some(v) = o.rate {
                rate(r, at.k("rate"), v);
            }
            if let Some(v) = o.channels {
                channels(r, at.k("channels"), v);
            }
        }
    }

    /// Bytes clips may use: the budget less the reservation.
    pub fn usable_bytes(&self) -> u64 {
        self.budget_bytes.saturating_sub(self.reserved_bytes)
    }

    /// What a clip of `behaviour` (from the bank folder named `bank`) is exported
    /// as, before any degradation: the profile's settings with the bank's override
    /// and then the behaviour's applied. The rate never exceeds the mix rate.
    pub fn target(&self, behaviour: &str, bank: &str, looped: bool) -> ClipTarget {
        let mut t = ClipTarget {
            rate: self.rate,
            channels: self.channels,
            codec: if looped {
                self.loop_codec
            } else {
                self.one_shot_codec
            },
        };
        for key in [bank, behaviour] {
            if let Some(o) = self.overrides.get(key) {
                t.rate = o.rate.unwrap_or(t.rate).min(self.rate);
                t.channels = o.channels.unwrap_or(t.channels).min(self.channels);
                let codec = if looped {
                    o.loop_codec
                } else {
                    o.one_shot_codec
                };
                t.codec = codec.unwrap_or(t.codec);
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_profile_validates() {
        for name in BUILTIN {
            let p = Platform::builtin(name).unwrap();
            assert_eq!(p.name, *name);
            assert!(p.usable_bytes() > 0);
        }
    }

    #[test]
    fn a_bad_field_is_named_with_its_line() {
        let text = "rate = 48000\nchannels = 3\none_shot_codec = \"pcm16\"\nloop_codec = \"pcm16\"\nbudget_bytes = 100\n";
        let e = Platform::parse(text, Path::new("platforms/x.toml")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("platforms/x.toml:2"), "{msg}");
        assert!(msg.contains("channels"), "{msg}");
    }

    #[test]
    fn a_behaviour_override_wins_over_its_bank_and_never_raises_the_rate() {
        let mut p = Platform::builtin("ps2").unwrap();
        p.overrides.insert(
            "rain".into(),
            Override {
                rate: Some(22_050),
                channels: Some(1),
                one_shot_codec: None,
                loop_codec: None,
            },
        );
        p.overrides.insert(
            "storm".into(),
            Override {
                rate: Some(96_000),
                channels: None,
                one_shot_codec: Some(Codec::Pcm16),
                loop_codec: None,
            },
        );
        let t = p.target("storm", "rain", false);
        assert_eq!(t.rate, p.rate, "an override cannot raise the rate");
        assert_eq!(t.channels, 1, "the bank's override applies");
        assert_eq!(t.codec, Codec::Pcm16, "the behaviour's override wins");
    }

    /// A valid profile with `fields` replacing or adding to a minimal set (no
    /// alignment, no reservation, no min_rate: their defaults apply).
    fn text(fields: &[(&str, &str)]) -> String {
        let mut all = vec![
            ("rate", "48000"),
            ("channels", "2"),
            ("one_shot_codec", "\"pcm16\""),
            ("loop_codec", "\"pcm16\""),
            ("budget_bytes", "1000"),
        ];
        for &(k, v) in fields {
            match all.iter_mut().find(|(key, _)| *key == k) {
                Some(slot) => slot.1 = v,
                None => all.push((k, v)),
            }
        }
        all.iter().map(|(k, v)| format!("{k} = {v}\n")).collect()
    }

    /// The fields the profile's diagnostics name (empty: it loads).
    fn refused(text: &str) -> Vec<String> {
        match Platform::parse(text, Path::new("platforms/handheld.toml")) {
            Ok(_) => Vec::new(),
            Err(PlatformError::Invalid(d)) => d.into_iter().map(|d| d.field).collect(),
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn omitted_fields_take_their_documented_defaults() {
        let p = Platform::parse(&text(&[]), Path::new("platforms/handheld.toml")).unwrap();
        assert_eq!(p.name, "handheld", "the name defaults to the file stem");
        assert_eq!(p.alignment, 1);
        assert_eq!(p.min_rate, 11_025);
        assert_eq!(p.byte_order, ByteOrder::Little);
        assert_eq!(p.reserved_bytes, 0);
        assert_eq!(p.usable_bytes(), 1000);
        let p = Platform::parse(
            &text(&[("reserved_bytes", "300")]),
            Path::new("platforms/handheld.toml"),
        )
        .unwrap();
        assert_eq!(p.usable_bytes(), 700, "the budget less the reservation");
    }

    /// Every range's both ends, inside and one step outside, each refused naming
    /// its own field.
    #[test]
    fn each_range_is_checked_at_both_ends_by_field() {
        let max_budget = MAX_BUDGET.to_string();
        let over_budget = (MAX_BUDGET + 1).to_string();
        let accepted: &[&[(&str, &str)]] = &[
            &[("rate", "8000")],
            &[("rate", "192000")],
            &[("min_rate", "8000")],
            &[("channels", "1")],
            &[("budget_bytes", &max_budget)],
            &[("budget_bytes", "1"), ("reserved_bytes", "0")],
            &[("reserved_bytes", "999")],
            &[("alignment", "4096")],
            &[("alignment", "1")],
            &[("name", "\"handheld-2\"")],
        ];
        for fields in accepted {
            assert_eq!(refused(&text(fields)), Vec::<String>::new(), "{fields:?}");
        }
        let refused_as: &[(&[(&str, &str)], &str)] = &[
            (&[("rate", "7999")], "rate"),
            (&[("rate", "192001")], "rate"),
            (&[("min_rate", "7999")], "min_rate"),
            (&[("channels", "0")], "channels"),
            (&[("channels", "3")], "channels"),
            (&[("budget_bytes", "0")], "budget_bytes"),
            (&[("budget_bytes", &over_budget)], "budget_bytes"),
            (&[("reserved_bytes", "1000")], "reserved_bytes"),
            (&[("alignment", "3")], "alignment"),
            (&[("alignment", "8192")], "alignment"),
            (&[("alignment", "0")], "alignment"),
            (&[("name", "\"a/b\"")], "name"),
            (&[("name", "\"../up\"")], "name"),
        ];
        for (fields, field) in refused_as {
            let got = refused(&text(fields));
            assert!(got.iter().any(|f| f == field), "{fields:?}: {got:?}");
        }
    }

    #[test]
    fn overrides_are_counted_and_their_fields_checked() {
        let table = |n: usize| -> String {
            (0..n)
                .map(|i| format!("[overrides.b{i}]\nrate = 8000\n"))
                .collect()
        };
        let base = text(&[]);
        assert!(refused(&format!("{base}{}", table(MAX_OVERRIDES))).is_empty());
        assert_eq!(
            refused(&format!("{base}{}", table(MAX_OVERRIDES + 1))),
            ["overrides"]
        );
        assert_eq!(
            refused(&format!(
                "{base}[overrides.rain]\nrate = 7999\nchannels = 3\n"
            )),
            ["overrides.rain.rate", "overrides.rain.channels"]
        );
    }

    /// A scratch profile folder, removed when dropped.
    struct Dir(PathBuf);
    impl Dir {
        fn new(tag: &str) -> Self {
            let d = std::env::temp_dir()
                .join(format!("animaudio-platform-{tag}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            std::fs::create_dir_all(d.join("profiles")).unwrap();
            Self(d)
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn find_prefers_a_file_falls_back_to_the_builtin_and_never_leaves_the_folder() {
        let d = Dir::new("find");
        let profiles = d.0.join("profiles");
        // No file: the built-in one.
        assert_eq!(
            Platform::find("ps2", &profiles).unwrap(),
            Platform::builtin("ps2").unwrap()
        );
        // A file of that name replaces it.
        std::fs::write(profiles.join("ps2.toml"), text(&[("rate", "44100")])).unwrap();
        let p = Platform::find("ps2", &profiles).unwrap();
        assert_eq!((p.name.as_str(), p.rate), ("ps2", 44_100));
        // Neither: unknown, naming the built-ins and the folder.
        let e = Platform::find("handheld", &profiles).unwrap_err();
        assert!(matches!(e, PlatformError::Unknown { .. }), "{e:?}");
        assert!(
            e.to_string().contains("pc, ps2, xbox, gamecube, mobile"),
            "{e}"
        );
        // A name reaching out of the folder is unknown, even where the file exists.
        std::fs::write(d.0.join("outside.toml"), text(&[])).unwrap();
        let e = Platform::find("../outside", &profiles).unwrap_err();
        assert!(matches!(e, PlatformError::Unknown { .. }), "{e:?}");
    }

    #[test]
    fn all_lists_the_builtins_in_order_then_other_profile_files_by_name() {
        let d = Dir::new("all");
        let profiles = d.0.join("profiles");
        std::fs::write(profiles.join("zed.toml"), text(&[])).unwrap();
        std::fs::write(profiles.join("handheld.toml"), text(&[])).unwrap();
        std::fs::write(profiles.join("pc.toml"), text(&[("rate", "44100")])).unwrap();
        std::fs::write(profiles.join("notes.txt"), "not a profile").unwrap();
        let all = Platform::all(&profiles).unwrap();
        let names: Vec<&str> = all.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            ["pc", "ps2", "xbox", "gamecube", "mobile", "handheld", "zed"]
        );
        assert_eq!(all[0].rate, 44_100, "pc.toml replaces the built-in pc");
    }
}
