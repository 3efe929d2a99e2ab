//! PNG files of the library's pictures (the `png` crate: pure Rust, no fonts).

use std::path::Path;

use anyhow::{Context, Result};

use animaudio::picture::Image;

/// Refuse `--png PATH` when the picture would replace something it must not: one of
/// the files in `keep` (the input, the render's `-o`: `render -o x.wav --png x.wav`
/// wrote the WAV, then the PNG over it), or an existing file that is not a PNG.
pub(crate) fn check_target(path: &Path, keep: &[&Path]) -> Result<()> {
    let absolute = |p: &Path| std::path::absolute(p).ok();
    if let Some(k) = keep
        .iter()
        .find(|k| super::same_file(path, k) || absolute(path) == absolute(k))
    {
        anyhow::bail!(
            "--png {}: the same file as {}, which the picture would replace",
            path.display(),
            k.display()
        );
    }
    match std::fs::metadata(path) {
        Err(_) => return Ok(()),
        // Not opened (opening a FIFO blocks), nor replaced by the rename.
        Ok(m) if !m.is_file() => anyhow::bail!(
            "--png {}: exists and is not a regular file: not replaced",
            path.display()
        ),
        Ok(_) => {}
    }
    let mut magic = [0u8; 8];
    let head = std::fs::File::open(path).and_then(|mut f| {
        use std::io::Read as _;
        f.read(&mut magic)
    });
    if head.is_ok_and(|n| n > 0) && &magic != b"\x89PNG\r\n\x1a\n" {
        anyhow::bail!(
            "--png {}: exists and is not a PNG: not overwritten",
            path.display()
        );
    }
    Ok(())
}

/// Write `img` to `path` as an 8-bit RGB PNG, atomically (a temporary file beside
/// it, renamed into place).
pub(crate) fn write(path: &Path, img: &Image) -> Result<()> {
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, img.width as u32, img.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().context("PNG header")?;
        w.write_image_data(&img.to_rgb8()).context("PNG data")?;
    }
    let name = path
        .file_name()
        .map_or_else(|| "picture".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let result = std::fs::write(&tmp, &bytes).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("{}: cannot write the picture", path.display()))
}

/// `inspect FILE --png OUT`: a WAV's spectrogram, or a crossfader behaviour's
/// crossfade gains of every layer over the driving parameter.
pub(crate) fn inspect(file: &Path, out: &Path) -> Result<()> {
    use animaudio::{Behavior, CompileOptions, Program};
    check_target(out, &[file])?;
    let is_wav = file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("wav"));
    let img = if is_wav {
        let clip = animaudio::clip::load_wav(file)?;
        animaudio::picture::clip_picture(&clip, 1200)
    } else {
        if super::is_patch(file) {
            anyhow::bail!(
                "{}: a patch has no picture; render it (animaudio synth) and inspect the WAV",
                file.display()
            );
        }
        let behavior = Behavior::load(file).map_err(super::behavior_error)?;
        let program = Program::compile(&behavior, &CompileOptions::default())
            .map_err(super::behavior_error)?;
        animaudio::picture::crossfade_picture(&program, 1200).with_context(|| {
            format!(
                "{}: only a crossfader has crossfade gains to draw; render it with --png instead",
                file.display()
            )
        })?
    };
    write(out, &img)
}
