//! What clip file names say: `engine_on_3000.wav` is a layer keyed 3000 in set
//! `on`; `gravel_03.wav` is variation 3 of group `gravel`.

use std::path::{Component, Path, PathBuf};

use super::AuthorError;
use crate::clip::load_wav;

/// One WAV found in the clips folder.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Found {
    /// Clip name as a behaviour writes it: the path below the bank, no extension.
    pub(crate) name: String,
    /// The file stem split on `_`.
    pub(crate) words: Vec<String>,
    /// The file's `smpl` loop, in frames.
    pub(crate) loop_frames: Option<[u64; 2]>,
}

impl Found {
    /// A trailing number (`engine_on_3000` → 3000), with the words before it.
    pub(crate) fn key(&self) -> Option<(f64, &[String])> {
        let (last, rest) = self.words.split_last()?;
        let k: f64 = last.parse().ok()?;
        k.is_finite().then_some((k, rest))
    }

    /// The group: the stem without a trailing variation number (`gravel_03` →
    /// `gravel`; `wind` → `wind`).
    pub(crate) fn group(&self) -> String {
        match self.key() {
            Some((_, rest)) if !rest.is_empty() => rest.join("_"),
            _ => self.words.join("_"),
        }
    }
}

/// Every `.wav` file under `dir` (one level of subfolders too), in name order,
/// decoded to check it and to read its loop.
pub(crate) fn scan(dir: &Path) -> Result<Vec<Found>, AuthorError> {
    let mut files = Vec::new();
    collect(dir, dir, 0, &mut files)?;
    files.sort();
    let mut out = Vec::with_capacity(files.len());
    for rel in files {
        let path = dir.join(&rel);
        let clip = load_wav(&path).map_err(|e| AuthorError::Edit(e.to_string()))?;
        let name = rel
            .with_extension("")
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join("/");
        let stem = rel
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        out.push(Found {
            name,
            words: stem.split('_').map(str::to_owned).collect(),
            loop_frames: clip.loop_points.map(|l| [l.start as u64, l.end as u64]),
        });
    }
    if out.is_empty() {
        return Err(AuthorError::Edit(format!(
            "{}: no .wav files found",
            dir.display()
        )));
    }
    Ok(out)
}

fn collect(
    root: &Path,
    dir: &Path,
    depth: usize,
    out: &mut Vec<PathBuf>,
) -> Result<(), AuthorError> {
    let entries = std::fs::read_dir(dir).map_err(|e| AuthorError::io(dir, e))?;
    for e in entries {
        let p = e.map_err(|e| AuthorError::io(dir, e))?.path();
        if p.is_dir() && depth == 0 {
            collect(root, &p, depth + 1, out)?;
        } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("wav")) {
            out.push(p.strip_prefix(root).unwrap_or(&p).to_owned());
        }
    }
    Ok(())
}

/// Groups in order of first appearance, each with its clips.
pub(crate) fn groups(found: &[Found]) -> Vec<(String, Vec<&Found>)> {
    let mut groups: Vec<(String, Vec<&Found>)> = Vec::new();
    for f in found {
        let g = f.group();
        match groups.iter_mut().find(|(n, _)| *n == g) {
            Some((_, v)) => v.push(f),
            None => groups.push((g, vec![f])),
        }
    }
    // `step_gravel`, `step_sand` → `gravel`, `sand`: drop a first word they share.
    let first = |g: &str| g.split_once('_').map(|(a, _)| a.to_owned());
    if groups.len() > 1 {
        if let Some(common) = first(&groups[0].0) {
            if groups
                .iter()
                .all(|(g, _)| first(g).as_deref() == Some(&common))
            {
                for (g, _) in &mut groups {
                    *g = g[common.len() + 1..].to_owned();
                }
            }
        }
    }
    groups
}

/// `to` relative to the folder `from` (lexically, after making both absolute).
pub(crate) fn relative(from: &Path, to: &Path) -> PathBuf {
    let abs = |p: &Path| {
        let p = if p.is_absolute() {
            p.to_owned()
        } else {
            std::env::current_dir().unwrap_or_default().join(p)
        };
        let mut out: Vec<Component<'_>> = Vec::new();
        for c in p.components() {
            match c {
                Component::CurDir => {}
                Component::ParentDir => {
                    if matches!(out.last(), Some(Component::Normal(_))) {
                        out.pop();
                    }
                }
                c => out.push(c),
            }
        }
        out.iter()
            .map(|c| c.as_os_str().to_owned())
            .collect::<Vec<_>>()
    };
    let (a, b) = (abs(from), abs(to));
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common <= 1 && b.len() > 1 {
        // Nothing shared but the root: the absolute path says more than ../../..
        return b.iter().collect();
    }
    let mut rel = PathBuf::new();
    for _ in common..a.len() {
        rel.push("..");
    }
    for c in &b[common..] {
        rel.push(c);
    }
    if rel.as_os_str().is_empty() {
        rel.push(".");
    }
    rel
}

#[cfg(test)]
mod tests {
    use super::*;

    fn found(stem: &str) -> Found {
        Found {
            name: stem.to_owned(),
            words: stem.split('_').map(str::to_owned).collect(),
            loop_frames: None,
        }
    }

    #[test]
    fn names_say_key_set_and_group() {
        let f = found("engine_on_3000");
        let (k, rest) = f.key().unwrap();
        assert_eq!((k, rest.last().map(String::as_str)), (3000.0, Some("on")));
        assert_eq!(found("gravel_03").group(), "gravel");
        assert_eq!(found("wind").group(), "wind");
        let all = [
            found("step_gravel_01"),
            found("step_sand_01"),
            found("step_gravel_02"),
        ];
        let g = groups(&all);
        assert_eq!(
            g.iter()
                .map(|(n, v)| (n.as_str(), v.len()))
                .collect::<Vec<_>>(),
            vec![("gravel", 2), ("sand", 1)]
        );
    }

    #[test]
    fn relative_paths() {
        assert_eq!(
            relative(Path::new("/a/behaviors"), Path::new("/a/samples/x")),
            PathBuf::from("../samples/x")
        );
        assert_eq!(
            relative(Path::new("/a"), Path::new("/a")),
            PathBuf::from(".")
        );
    }
}
