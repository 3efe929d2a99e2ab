//! Loose files, for a platform's own tools and for checking against other
//! decoders: `.vag` (PS-ADPCM), `.dsp` (DSP-ADPCM), WAV (PCM16, IMA 0x0011, Xbox
//! 0x0069, with a `smpl` loop), and GENH (a generic header ffmpeg reads, used for
//! stereo PS-ADPCM and for DSP).
//!
//! Readers check every size against the bytes there are before using it and name
//! what is wrong; no input makes them panic or allocate more than the file's size.

use super::LoopPoints;
use super::{
    dsp_adpcm, ima, ps_adpcm, xbox, Codec, CodecError, CodecExtra, DspChannel, Encoded,
    MAX_CHANNELS, MAX_FRAMES,
};

fn bad(format: &'static str, message: impl Into<String>) -> CodecError {
    CodecError::BadFile {
        format,
        message: message.into(),
    }
}

fn be32(b: &[u8], at: usize) -> u32 {
    u32::from_be_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
fn be16(b: &[u8], at: usize) -> u16 {
    u16::from_be_bytes([b[at], b[at + 1]])
}
fn le32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
fn le16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn need(enc: &Encoded, codec: Codec, format: &'static str) -> Result<(), CodecError> {
    if enc.codec != codec {
        return Err(bad(format, format!("holds {codec}, not {}", enc.codec)));
    }
    let needed = codec.payload_bytes(
        usize::from(enc.channels),
        enc.frames,
        enc.loop_points.is_some(),
    );
    if enc.data.len() < needed {
        return Err(CodecError::ShortPayload {
            codec,
            frames: enc.frames,
            channels: enc.channels,
            needed,
            found: enc.data.len(),
        });
    }
    Ok(())
}

// ---------------------------------------------------------------------- VAG

/// Bytes of a `.vag` header.
const VAG_HEADER: usize = 0x30;

/// A `.vag` file: the 0x30-byte big-endian header (`VAGp`, version 0x20, data
/// size, rate, name), a zero frame, then the frames with their loop flags. The
/// frame count is rounded up to whole 28-sample frames.
///
/// # Errors
/// The clip is not mono PS-ADPCM (a `.vag` holds one channel: stereo goes in a
/// GENH file, [`write_genh`]) or its payload is short.
pub fn write_vag(enc: &Encoded) -> Result<Vec<u8>, CodecError> {
    need(enc, Codec::PsAdpcm, "vag")?;
    if enc.channels != 1 {
        return Err(bad(
            "vag",
            "a .vag holds one channel; write stereo PS-ADPCM as GENH",
        ));
    }
    let size = (ps_adpcm::FRAME_BYTES + enc.data.len()) as u32;
    let mut out = Vec::with_capacity(VAG_HEADER + size as usize);
    out.extend_from_slice(b"VAGp");
    out.extend_from_slice(&0x20u32.to_be_bytes());
    out.extend_from_slice(&0u32.to_be_bytes());
    out.extend_from_slice(&size.to_be_bytes());
    out.extend_from_slice(&enc.rate.to_be_bytes());
    out.extend_from_slice(&[0; 12]);
    out.extend_from_slice(&[0; 16]);
    out.extend_from_slice(&[0; ps_adpcm::FRAME_BYTES]);
    out.extend_from_slice(&enc.data);
    Ok(out)
}

/// Reads a `.vag`: the loop from the frames' flags (loop start; loop end with
/// repeat), the end from the first end flag; a leading all-zero frame is dropped.
///
/// # Errors
/// [`CodecError::BadFile`] naming what is wrong: short header, wrong magic, a data
/// size past the end of the file or not whole frames, a bad rate.
pub fn read_vag(bytes: &[u8]) -> Result<Encoded, CodecError> {
    if bytes.len() < VAG_HEADER {
        return Err(bad(
            "vag",
            format!("{} bytes: shorter than the 48-byte header", bytes.len()),
        ));
    }
    if &bytes[..4] != b"VAGp" {
        return Err(bad("vag", "no `VAGp` magic at offset 0"));
    }
    let size = be32(bytes, 12) as usize;
    let rate = be32(bytes, 16);
    super::check_rate(rate)
        .map_err(|_| bad("vag", format!("offset 0x10: sample rate {rate} Hz")))?;
    let body = &bytes[VAG_HEADER..];
    if size > body.len() {
        return Err(bad(
            "vag",
            format!(
                "truncated: the header says {size} data bytes, the file holds {}",
                body.len()
            ),
        ));
    }
    if !size.is_multiple_of(ps_adpcm::FRAME_BYTES) {
        return Err(bad(
            "vag",
            format!("data size {size} is not whole 16-byte frames"),
        ));
    }
    let mut data = &body[..size];
    if data.len() >= ps_adpcm::FRAME_BYTES && data[..ps_adpcm::FRAME_BYTES].iter().all(|&b| b == 0)
    {
        data = &data[ps_adpcm::FRAME_BYTES..];
    }
    let n = data.len() / ps_adpcm::FRAME_BYTES;
    let (mut start, mut frames, mut looped) = (None, n * ps_adpcm::FRAME_SAMPLES, false);
    for f in 0..n {
        let flags = data[f * ps_adpcm::FRAME_BYTES + 1];
        if flags & ps_adpcm::FLAG_LOOP_START != 0 && start.is_none() {
            start = Some(f * ps_adpcm::FRAME_SAMPLES);
        }
        if flags & ps_adpcm::FLAG_LOOP_END != 0 {
            if flags & ps_adpcm::FLAG_REPEAT != 0 && start.is_some() {
                frames = (f + 1) * ps_adpcm::FRAME_SAMPLES;
                looped = true;
            } else {
                // End + mute: this frame is the closing one, not played.
                frames = f * ps_adpcm::FRAME_SAMPLES;
            }
            break;
        }
    }
    if frames == 0 {
        return Err(bad("vag", "no audio frames"));
    }
    if frames > MAX_FRAMES {
        return Err(CodecError::TooLong(frames));
    }
    let loop_points = match (looped, start) {
        (true, Some(s)) => Some(LoopPoints {
            start: s,
            end: frames,
        }),
        _ => None,
    };
    let keep = ps_adpcm::frames_in_payload(frames, looped).min(n) * ps_adpcm::FRAME_BYTES;
    Ok(Encoded {
        codec: Codec::PsAdpcm,
        channels: 1,
        rate,
        frames,
        loop_points,
        data: data[..keep].to_vec(),
        extra: CodecExtra::default(),
    })
}

// ---------------------------------------------------------------------- DSP

/// Bytes of a `.dsp` header.
const DSP_HEADER: usize = 0x60;

/// The nibble address of sample `s`: two header nibbles per 16-nibble frame.
fn nibble_address(s: usize) -> u32 {
    ((s / 14) * 16 + s % 14 + 2) as u32
}

fn sample_of(addr: u32) -> Option<usize> {
    let a = addr as usize;
    (a % 16 >= 2).then(|| (a / 16) * 14 + a % 16 - 2)
}

/// A `.dsp` file: the 0x60-byte big-endian header (sample and nibble counts,
/// rate, loop flag and nibble addresses, 16 coefficients, gain, predictor/scale
/// and history at the start and at the loop start; hcs64 `dspheaders.txt`),
/// then the frames.
///
/// # Errors
/// The clip is not mono DSP-ADPCM (a `.dsp` holds one channel; stereo ships as
/// two files or a GENH file) or its payload is short.
pub fn write_dsp(enc: &Encoded) -> Result<Vec<u8>, CodecError> {
    need(enc, Codec::DspAdpcm, "dsp")?;
    if enc.channels != 1 || enc.extra.dsp.len() != 1 {
        return Err(bad(
            "dsp",
            "a .dsp holds one channel; write stereo DSP-ADPCM as GENH",
        ));
    }
    let ch = &enc.extra.dsp[0];
    let s = enc.frames;
    let nibbles = (s / 14) * 16 + if s.is_multiple_of(14) { 0 } else { s % 14 + 2 };
    let mut h = Vec::with_capacity(DSP_HEADER + enc.data.len());
    h.extend_from_slice(&(s as u32).to_be_bytes());
    h.extend_from_slice(&(nibbles as u32).to_be_bytes());
    h.extend_from_slice(&enc.rate.to_be_bytes());
    let (flag, ls, le) = match enc.loop_points {
        Some(lp) => (1u16, nibble_address(lp.start), nibble_address(lp.end - 1)),
        None => (0, 2, nibbles.saturating_sub(1) as u32),
    };
    h.extend_from_slice(&flag.to_be_bytes());
    h.extend_from_slice(&0u16.to_be_bytes()); // format 0: ADPCM
    h.extend_from_slice(&ls.to_be_bytes());
    h.extend_from_slice(&le.to_be_bytes());
    h.extend_from_slice(&2u32.to_be_bytes()); // current address: the first sample
    for pair in ch.coefs {
        h.extend_from_slice(&pair[0].to_be_bytes());
        h.extend_from_slice(&pair[1].to_be_bytes());
    }
    h.extend_from_slice(&ch.gain.to_be_bytes());
    h.extend_from_slice(&ch.pred_scale.to_be_bytes());
    h.extend_from_slice(&ch.hist[0].to_be_bytes());
    h.extend_from_slice(&ch.hist[1].to_be_bytes());
    h.extend_from_slice(&ch.loop_pred_scale.to_be_bytes());
    h.extend_from_slice(&ch.loop_hist[0].to_be_bytes());
    h.extend_from_slice(&ch.loop_hist[1].to_be_bytes());
    h.resize(DSP_HEADER, 0);
    h.extend_from_slice(&enc.data[..dsp_adpcm::bytes_per_channel(s)]);
    Ok(h)
}

/// Reads a `.dsp` file.
///
/// # Errors
/// [`CodecError::BadFile`] naming the field: short header or data, a format other
/// than ADPCM, loop addresses that are not sample addresses or lie outside the
/// samples, predictor/scale bytes that do not exist, a bad rate.
pub fn read_dsp(bytes: &[u8]) -> Result<Encoded, CodecError> {
    if bytes.len() < DSP_HEADER {
        return Err(bad(
            "dsp",
            format!("{} bytes: shorter than the 96-byte header", bytes.len()),
        ));
    }
    let frames = be32(bytes, 0) as usize;
    let rate = be32(bytes, 8);
    if frames == 0 {
        return Err(bad("dsp", "offset 0x00: sample count is 0"));
    }
    if frames > MAX_FRAMES {
        return Err(CodecError::TooLong(frames));
    }
    super::check_rate(rate)
        .map_err(|_| bad("dsp", format!("offset 0x08: sample rate {rate} Hz")))?;
    if be16(bytes, 0x0e) != 0 {
        return Err(bad(
            "dsp",
            format!("offset 0x0e: format {} is not ADPCM (0)", be16(bytes, 0x0e)),
        ));
    }
    let per = dsp_adpcm::bytes_per_channel(frames);
    let body = &bytes[DSP_HEADER..];
    if body.len() < per {
        return Err(bad(
            "dsp",
            format!(
                "truncated: {frames} samples need {per} data bytes, the file holds {}",
                body.len()
            ),
        ));
    }
    let loop_points = match be16(bytes, 0x0c) {
        0 => None,
        1 => {
            let (ls, le) = (be32(bytes, 0x10), be32(bytes, 0x14));
            let (Some(start), Some(last)) = (sample_of(ls), sample_of(le)) else {
                return Err(bad(
                    "dsp",
                    format!("loop addresses {ls:#x}..{le:#x} point at frame headers"),
                ));
            };
            if start > last || last >= frames {
                return Err(bad(
                    "dsp",
                    format!("loop {start}..={last} lies outside the {frames} samples"),
                ));
            }
            Some(LoopPoints {
                start,
                end: last + 1,
            })
        }
        f => return Err(bad("dsp", format!("offset 0x0c: loop flag {f} (0 or 1)"))),
    };
    let mut ch = DspChannel::default();
    for (p, pair) in ch.coefs.iter_mut().enumerate() {
        *pair = [
            be16(bytes, 0x1c + 4 * p) as i16,
            be16(bytes, 0x1e + 4 * p) as i16,
        ];
    }
    ch.gain = be16(bytes, 0x3c);
    ch.pred_scale = be16(bytes, 0x3e);
    ch.hist = [be16(bytes, 0x40) as i16, be16(bytes, 0x42) as i16];
    ch.loop_pred_scale = be16(bytes, 0x44);
    ch.loop_hist = [be16(bytes, 0x46) as i16, be16(bytes, 0x48) as i16];
    dsp_adpcm::check_pred_scale(ch.pred_scale, "offset 0x3e: pred_scale")
        .and_then(|()| {
            dsp_adpcm::check_pred_scale(ch.loop_pred_scale, "offset 0x44: loop_pred_scale")
        })
        .map_err(|e| bad("dsp", e.to_string()))?;
    Ok(Encoded {
        codec: Codec::DspAdpcm,
        channels: 1,
        rate,
        frames,
        loop_points,
        data: body[..per].to_vec(),
        extra: CodecExtra { dsp: vec![ch] },
    })
}

// ---------------------------------------------------------------------- GENH

/// A GENH file (the generic header of vgmstream and ffmpeg's `genh` demuxer) for
/// PS-ADPCM (codec 0, interleave 16) or DSP-ADPCM (codec 12, interleave 8, the
/// coefficients big-endian after the header): how ffmpeg decodes stereo
/// PS-ADPCM and any DSP. Loop flags are kept in the PS frames; GENH's own loop
/// fields are left 0.
///
/// # Errors
/// Another codec, or a short payload.
pub fn write_genh(enc: &Encoded) -> Result<Vec<u8>, CodecError> {
    let channels = usize::from(enc.channels);
    let (codec_id, interleave, body) = match enc.codec {
        Codec::PsAdpcm => {
            need(enc, Codec::PsAdpcm, "genh")?;
            (0u32, ps_adpcm::FRAME_BYTES, enc.data.clone())
        }
        Codec::DspAdpcm => {
            need(enc, Codec::DspAdpcm, "genh")?;
            // Channels one after another → interleaved frame by frame.
            let per = dsp_adpcm::bytes_per_channel(enc.frames);
            let mut body = Vec::with_capacity(per * channels);
            for f in 0..per / dsp_adpcm::FRAME_BYTES {
                for c in 0..channels {
                    let at = c * per + f * dsp_adpcm::FRAME_BYTES;
                    body.extend_from_slice(&enc.data[at..at + dsp_adpcm::FRAME_BYTES]);
                }
            }
            (12, dsp_adpcm::FRAME_BYTES, body)
        }
        other => {
            return Err(bad(
                "genh",
                format!("GENH here holds ps-adpcm or dsp-adpcm, not {other}"),
            ))
        }
    };
    const HEADER: usize = 0x3c;
    let coef_bytes = if codec_id == 12 { 32 * channels } else { 0 };
    let start = (HEADER + coef_bytes) as u32;
    let mut h = Vec::with_capacity(start as usize + body.len());
    h.extend_from_slice(b"GENH");
    for v in [
        channels as u32,
        interleave as u32,
        enc.rate,
        0,
        enc.frames as u32,
        codec_id,
        start,
        start,
    ] {
        h.extend_from_slice(&v.to_le_bytes());
    }
    let coef_at = |c: usize| {
        if codec_id == 12 {
            (HEADER + 32 * c) as u32
        } else {
            0
        }
    };
    for v in [coef_at(0), coef_at(1.min(channels - 1)), 0, 0, 0, 0] {
        h.extend_from_slice(&v.to_le_bytes());
    }
    for ch in &enc.extra.dsp {
        for pair in ch.coefs {
            h.extend_from_slice(&pair[0].to_be_bytes());
            h.extend_from_slice(&pair[1].to_be_bytes());
        }
    }
    h.extend_from_slice(&body);
    Ok(h)
}

/// Reads a GENH file as [`write_genh`] writes it (PS-ADPCM interleave 16, DSP
/// interleave 8); the clip is read as a one-shot of the header's sample count.
///
/// # Errors
/// [`CodecError::BadFile`]: short header, another codec or interleave, a data or
/// coefficient offset past the end, data shorter than the sample count needs.
pub fn read_genh(bytes: &[u8]) -> Result<Encoded, CodecError> {
    const HEADER: usize = 0x3c;
    if bytes.len() < HEADER || &bytes[..4] != b"GENH" {
        return Err(bad("genh", "no `GENH` header"));
    }
    let field = |i: usize| le32(bytes, 4 + 4 * i);
    let (channels, interleave, rate, frames, codec_id, start) = (
        field(0) as usize,
        field(1) as usize,
        field(2),
        field(4) as usize,
        field(5),
        field(6) as usize,
    );
    if channels == 0 || channels > MAX_CHANNELS {
        return Err(bad(
            "genh",
            format!("offset 0x04: {channels} channels (1 or 2)"),
        ));
    }
    super::check_rate(rate)
        .map_err(|_| bad("genh", format!("offset 0x0c: sample rate {rate} Hz")))?;
    if frames == 0 || frames > MAX_FRAMES {
        return Err(bad("genh", format!("offset 0x14: {frames} samples")));
    }
    let body = bytes.get(start..).ok_or_else(|| {
        bad(
            "genh",
            format!("offset 0x1c: data offset {start} is past the end"),
        )
    })?;
    let (codec, want) = match codec_id {
        0 => (Codec::PsAdpcm, ps_adpcm::FRAME_BYTES),
        12 => (Codec::DspAdpcm, dsp_adpcm::FRAME_BYTES),
        c => {
            return Err(bad(
                "genh",
                format!("offset 0x18: codec {c} (this reader takes 0, PS-ADPCM, and 12, DSP)"),
            ))
        }
    };
    if interleave != want {
        return Err(bad(
            "genh",
            format!("offset 0x08: interleave {interleave} ({codec} takes {want})"),
        ));
    }
    let needed = codec.payload_bytes(channels, frames, false);
    if body.len() < needed {
        return Err(bad(
            "genh",
            format!("truncated: {frames} samples × {channels} channels need {needed} data bytes, the file holds {}", body.len()),
        ));
    }
    let mut extra = CodecExtra::default();
    let data = if codec == Codec::DspAdpcm {
        for c in 0..channels {
            let at = field(8 + c.min(1)) as usize;
            let coefs = bytes.get(at..at.saturating_add(32)).ok_or_else(|| {
                bad(
                    "genh",
                    format!("coefficients of channel {c} at {at} run past the end"),
                )
            })?;
            let mut ch = DspChannel::default();
            for (p, pair) in ch.coefs.iter_mut().enumerate() {
                *pair = [be16(coefs, 4 * p) as i16, be16(coefs, 4 * p + 2) as i16];
            }
            extra.dsp.push(ch);
        }
        // Interleaved frame by frame → channels one after another.
        let per = dsp_adpcm::bytes_per_channel(frames);
        let mut planar = vec![0u8; per * channels];
        for f in 0..per / want {
            for c in 0..channels {
                let src = (f * channels + c) * want;
                planar[c * per + f * want..c * per + (f + 1) * want]
                    .copy_from_slice(&body[src..src + want]);
            }
        }
        planar
    } else {
        body[..needed].to_vec()
    };
    Ok(Encoded {
        codec,
        channels: channels as u16,
        rate,
        frames,
        loop_points: None,
        data,
        extra,
    })
}

// ---------------------------------------------------------------------- WAV

/// A WAV file: PCM16, IMA (0x0011: 512-byte blocks per channel, 1017 frames) or
/// Xbox ADPCM (0x0069: 36-byte blocks, 64 frames), chosen by the codec; ADPCM
/// files carry a `fact` chunk (the frame count), a looped clip a `smpl` loop.
///
/// # Errors
/// A codec with no WAV form, or a short payload.
pub fn write_wav(enc: &Encoded) -> Result<Vec<u8>, CodecError> {
    let ch = u32::from(enc.channels);
    let (tag, block_align, bits, spb): (u16, u32, u16, u32) = match enc.codec {
        Codec::Pcm16 => (1, 2 * ch, 16, 1),
        Codec::Ima => (
            0x11,
            ima::BLOCK_BYTES as u32 * ch,
            4,
            ima::SAMPLES_PER_BLOCK as u32,
        ),
        Codec::XboxAdpcm => (
            0x69,
            xbox::BLOCK_BYTES as u32 * ch,
            4,
            xbox::SAMPLES_PER_BLOCK as u32,
        ),
        other => {
            return Err(bad(
                "wav",
                format!("{other} has no WAV form (use .vag, .dsp or GENH)"),
            ))
        }
    };
    need(enc, enc.codec, "wav")?;
    let data =
        &enc.data[..enc
            .codec
            .payload_bytes(ch as usize, enc.frames, enc.loop_points.is_some())];
    let mut fmt = Vec::with_capacity(20);
    fmt.extend_from_slice(&tag.to_le_bytes());
    fmt.extend_from_slice(&(ch as u16).to_le_bytes());
    fmt.extend_from_slice(&enc.rate.to_le_bytes());
    let byte_rate = (u64::from(enc.rate) * u64::from(block_align) / u64::from(spb)) as u32;
    fmt.extend_from_slice(&byte_rate.to_le_bytes());
    fmt.extend_from_slice(&(block_align as u16).to_le_bytes());
    fmt.extend_from_slice(&bits.to_le_bytes());
    if tag != 1 {
        fmt.extend_from_slice(&2u16.to_le_bytes());
        fmt.extend_from_slice(&(spb as u16).to_le_bytes());
    }
    let mut chunks: Vec<(&[u8; 4], Vec<u8>)> = vec![(b"fmt ", fmt)];
    if tag != 1 {
        chunks.push((b"fact", (enc.frames as u32).to_le_bytes().to_vec()));
    }
    if let Some(lp) = enc.loop_points {
        let mut smpl = vec![0u8; 36 + 24];
        let period = 1_000_000_000u32.checked_div(enc.rate).unwrap_or(0);
        smpl[8..12].copy_from_slice(&period.to_le_bytes());
        smpl[12..16].copy_from_slice(&60u32.to_le_bytes());
        smpl[28..32].copy_from_slice(&1u32.to_le_bytes());
        smpl[36 + 8..36 + 12].copy_from_slice(&(lp.start as u32).to_le_bytes());
        smpl[36 + 12..36 + 16].copy_from_slice(&((lp.end - 1) as u32).to_le_bytes());
        chunks.push((b"smpl", smpl));
    }
    chunks.push((b"data", data.to_vec()));
    let body: usize = chunks.iter().map(|(_, c)| 8 + c.len() + c.len() % 2).sum();
    let mut out = Vec::with_capacity(12 + body);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&((4 + body) as u32).to_le_bytes());
    out.extend_from_slice(b"WAVE");
    for (id, c) in chunks {
        out.extend_from_slice(id);
        out.extend_from_slice(&(c.len() as u32).to_le_bytes());
        out.extend_from_slice(&c);
        if c.len() % 2 == 1 {
            out.push(0);
        }
    }
    Ok(out)
}

/// The chunks of a RIFF/WAVE file that matter here.
struct WavChunks<'a> {
    fmt: &'a [u8],
    fact: Option<&'a [u8]>,
    smpl: Option<&'a [u8]>,
    data: &'a [u8],
}

fn wav_chunks(bytes: &[u8]) -> Result<WavChunks<'_>, CodecError> {
    if bytes.len() < 12 || &bytes[..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return Err(bad("wav", "not a WAV file (no RIFF/WAVE header)"));
    }
    let (mut fmt, mut fact, mut smpl, mut data) = (None, None, None, None);
    let mut at = 12usize;
    while at + 8 <= bytes.len() {
        let id = &bytes[at..at + 4];
        let len = le32(bytes, at + 4) as usize;
        let body = at + 8;
        let end = body.checked_add(len).filter(|&e| e <= bytes.len());
        let Some(end) = end else {
            if id == b"data" {
                return Err(bad(
                    "wav",
                    format!(
                        "truncated: the data chunk at offset {at} says {len} bytes, {} remain",
                        bytes.len() - body
                    ),
                ));
            }
            return Err(bad(
                "wav",
                format!(
                    "truncated: chunk `{}` at offset {at} runs past the end",
                    String::from_utf8_lossy(id)
                ),
            ));
        };
        let c = &bytes[body..end];
        match id {
            b"fmt " => fmt = Some(c),
            b"fact" => fact = Some(c),
            b"smpl" => smpl = Some(c),
            b"data" => data = Some(c),
            _ => {}
        }
        at = end + len % 2;
    }
    Ok(WavChunks {
        fmt: fmt.ok_or_else(|| bad("wav", "no fmt chunk"))?,
        fact,
        smpl,
        data: data.ok_or_else(|| bad("wav", "no data chunk"))?,
    })
}

/// The format of a WAV's fmt chunk.
struct WavFormat {
    tag: u16,
    channels: u16,
    rate: u32,
    block_align: usize,
    bits: u16,
}

fn wav_format(fmt: &[u8]) -> Result<WavFormat, CodecError> {
    if fmt.len() < 16 {
        return Err(bad(
            "wav",
            format!("fmt chunk is {} bytes, at least 16 needed", fmt.len()),
        ));
    }
    let f = WavFormat {
        tag: le16(fmt, 0),
        channels: le16(fmt, 2),
        rate: le32(fmt, 4),
        block_align: usize::from(le16(fmt, 12)),
        bits: le16(fmt, 14),
    };
    if f.channels == 0 || usize::from(f.channels) > MAX_CHANNELS {
        return Err(bad("wav", format!("fmt: {} channels (1 or 2)", f.channels)));
    }
    super::check_rate(f.rate).map_err(|_| bad("wav", format!("fmt: sample rate {} Hz", f.rate)))?;
    Ok(f)
}

/// Reads a WAV holding PCM16, IMA (0x0011, 512-byte blocks per channel) or Xbox
/// ADPCM (0x0069), with its `smpl` loop.
///
/// # Errors
/// [`CodecError::BadFile`]: not RIFF/WAVE, a chunk running past the end, another
/// format or block size, data that is not whole blocks, a `fact` count or loop
/// beyond the data.
pub fn read_wav_adpcm(bytes: &[u8]) -> Result<Encoded, CodecError> {
    let chunks = wav_chunks(bytes)?;
    let f = wav_format(chunks.fmt)?;
    let ch = usize::from(f.channels);
    let (codec, block, spb) = match (f.tag, f.bits) {
        (1, 16) => (Codec::Pcm16, 2 * ch, 1),
        (0x11, 4) => (Codec::Ima, ima::BLOCK_BYTES * ch, ima::SAMPLES_PER_BLOCK),
        (0x69, 4) => (Codec::XboxAdpcm, xbox::BLOCK_BYTES * ch, xbox::SAMPLES_PER_BLOCK),
        (tag, bits) => {
            return Err(bad(
                "wav",
                format!("fmt: format {tag:#06x} with {bits} bits is not PCM16, IMA (0x0011, 4 bits) or Xbox ADPCM (0x0069, 4 bits)"),
            ))
        }
    };
    if f.block_align != block {
        return Err(bad(
            "wav",
            format!(
                "fmt: block_align {} (this reader takes {block} for {codec} with {ch} channel(s))",
                f.block_align
            ),
        ));
    }
    if chunks.data.len() % block != 0 {
        return Err(bad(
            "wav",
            format!(
                "data is {} bytes, not whole {block}-byte blocks (truncated?)",
                chunks.data.len()
            ),
        ));
    }
    let capacity = chunks.data.len() / block * spb;
    let frames = match chunks.fact {
        Some(fact) if codec != Codec::Pcm16 => {
            if fact.len() < 4 {
                return Err(bad("wav", "fact chunk shorter than 4 bytes"));
            }
            let n = le32(fact, 0) as usize;
            if n > capacity {
                return Err(bad(
                    "wav",
                    format!("truncated: fact says {n} frames, the data holds {capacity}"),
                ));
            }
            n
        }
        _ => capacity,
    };
    if frames == 0 {
        return Err(bad("wav", "no frames"));
    }
    if frames > MAX_FRAMES {
        return Err(CodecError::TooLong(frames));
    }
    let loop_points = match chunks.smpl {
        Some(s) if s.len() >= 36 && le32(s, 28) > 0 => {
            if s.len() < 60 {
                return Err(bad("wav", "smpl loop truncated"));
            }
            let (start, last) = (le32(s, 44) as usize, le32(s, 48) as usize);
            if start > last || last >= frames {
                return Err(bad(
                    "wav",
                    format!("smpl loop {start}..={last} outside the {frames} frames"),
                ));
            }
            Some(LoopPoints {
                start,
                end: last + 1,
            })
        }
        _ => None,
    };
    Ok(Encoded {
        codec,
        channels: f.channels,
        rate: f.rate,
        frames,
        loop_points,
        data: chunks.data.to_vec(),
        extra: CodecExtra::default(),
    })
}

/// Decodes an IMA ADPCM WAV (0x0011) of any block size — another encoder's file,
/// say — to planar i16, with the given rounding. For comparing encoders; playback
/// uses [`read_wav_adpcm`]'s fixed layout.
///
/// # Errors
/// As [`read_wav_adpcm`], for any block size of at least 4 bytes per channel.
pub fn decode_ima_wav(
    bytes: &[u8],
    rounding: super::Rounding,
) -> Result<(u32, Vec<Vec<i16>>), CodecError> {
    let chunks = wav_chunks(bytes)?;
    let f = wav_format(chunks.fmt)?;
    let ch = usize::from(f.channels);
    if f.tag != 0x11 || f.bits != 4 {
        return Err(bad(
            "wav",
            format!(
                "fmt: format {:#06x} with {} bits is not IMA ADPCM",
                f.tag, f.bits
            ),
        ));
    }
    if f.block_align < 8 * ch || f.block_align % (4 * ch) != 0 {
        return Err(bad(
            "wav",
            format!(
                "fmt: block_align {} does not fit {ch} channel(s)",
                f.block_align
            ),
        ));
    }
    let layout = ima::Layout {
        block_bytes: f.block_align / ch,
        samples_per_block: (f.block_align / ch - 4) * 2 + 1,
    };
    let blocks = chunks.data.len() / f.block_align;
    let mut frames = blocks * layout.samples_per_block;
    if let Some(fact) = chunks.fact.filter(|c| c.len() >= 4) {
        frames = frames.min(le32(fact, 0) as usize);
    }
    let mut out = vec![Vec::with_capacity(frames); ch];
    for (c, o) in out.iter_mut().enumerate() {
        let at = super::decoder::At {
            data: chunks.data,
            channels: ch,
            channel: c,
            frames,
            rounding,
        };
        let mut st = super::decoder::ChannelState::default();
        for k in 0..frames {
            match ima::decode_in(layout, &at, &mut st, k) {
                Some(s) => o.push(s),
                None => break,
            }
        }
    }
    Ok((f.rate, out))
}
