//! The control-thread entry points for bundles: opening one from a file or from
//! memory, listing its behaviours, and loading one of them as a program.

use std::ffi::{c_char, CString};
use std::path::PathBuf;

use crate::bundle::{Bundle, ClipDecoding};

use super::control::{with_engine, AnimaudioEngine};
use super::guard::{self, Failure};
use super::*;

/// A bundle held by an engine, with its behaviours' names as C strings (handed
/// out by `animaudio_bundle_behavior_name`, so they live until the bundle is
/// closed).
pub(super) struct OpenBundle {
    bundle: Bundle,
    names: Vec<CString>,
}

impl AnimaudioEngine {
    fn bundle(&self, b: AnimaudioBundle) -> Result<&OpenBundle, Failure> {
        match self.bundles.get(b.index as usize) {
            Some(Some(open)) if b.generation == self.tag => Ok(open),
            _ => Err(Failure::stale("bundle")),
        }
    }

    /// Let go of an open bundle: its index stays taken, so its handle is stale.
    fn close_bundle(&mut self, b: AnimaudioBundle) -> Result<(), Failure> {
        self.bundle(b)?;
        self.bundles[b.index as usize] = None;
        Ok(())
    }

    /// Keep an opened bundle and write its handle.
    fn add_bundle(
        &mut self,
        bundle: Bundle,
        out: &mut std::mem::MaybeUninit<AnimaudioBundle>,
    ) -> Result<(), Failure> {
        if self.bundles.len() >= u32::MAX as usize {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_LENGTH,
                "too many bundles open",
            ));
        }
        let names = bundle
            .behaviours()
            .iter()
            // A name holding a NUL cannot be a C string; the bundle's reader
            // accepts any UTF-8, so it is shown with the NUL replaced (loading
            // it by its real name still works).
            .map(|b| CString::new(b.name.replace('\0', "\u{fffd}")).unwrap_or_default())
            .collect();
        out.write(AnimaudioBundle {
            index: self.bundles.len() as u32,
            generation: self.tag,
        });
        self.bundles.push(Some(OpenBundle { bundle, names }));
        Ok(())
    }
}

/// Open a bundle file (`path`, `path_len` bytes): read it, check every byte of it
/// (header, index and clip checksums, every field), and write its handle to
/// `*bundle`. The engine holds it (its clips stay encoded, shared by every program
/// loaded from it) until `animaudio_bundle_close` or the engine is destroyed. Control thread; reads the file
/// and allocates.
///
/// Returns `ANIMAUDIO_ERROR_IO` if the file cannot be read,
/// `ANIMAUDIO_ERROR_INVALID_BUNDLE` if it is not a bundle or is damaged
/// (truncated, a CRC-32 that does not match, a field out of range),
/// `ANIMAUDIO_ERROR_BUNDLE_VERSION` for another format version; the message names
/// the file and what is wrong.
///
/// # Safety
/// `engine` as for every control call; `path` points to `path_len` readable bytes;
/// `bundle` to a writable `AnimaudioBundle`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_open_bundle_file(
    engine: *mut AnimaudioEngine,
    path: *const c_char,
    path_len: usize,
    bundle: *mut AnimaudioBundle,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `bundle` is writable when not null (the caller's promise).
        let out = unsafe { guard::out(bundle, "bundle") }?;
        // SAFETY: `path` points to `path_len` readable bytes (the caller's promise).
        let path = unsafe { guard::path(path, path_len, "path") }?;
        let opened = Bundle::open(&path)?;
        e.add_bundle(opened, out)
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Open a bundle from memory: `bytes`, `len` bytes of a bundle file that the game
/// loaded itself (from its archive, a pack file, the network). They are checked
/// as a file is and copied: the buffer may be freed when the call returns. `name`
/// (`name_len` bytes; may be null when 0, then "<memory>") names the bundle in
/// messages, a file's path or an archive entry, say. Otherwise as
/// `animaudio_open_bundle_file` (`ANIMAUDIO_ERROR_INVALID_BUNDLE` also for more
/// than 1 GiB). Control thread.
///
/// # Safety
/// `engine` as for every control call; `bytes` points to `len` readable bytes
/// that do not change during the call; `name` to `name_len` readable bytes (or is
/// null with 0); `bundle` to a writable `AnimaudioBundle`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_open_bundle_memory(
    engine: *mut AnimaudioEngine,
    bytes: *const u8,
    len: usize,
    name: *const c_char,
    name_len: usize,
    bundle: *mut AnimaudioBundle,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `bundle` is writable when not null (the caller's promise).
        let out = unsafe { guard::out(bundle, "bundle") }?;
        // SAFETY: `bytes` points to `len` readable bytes (the caller's promise).
        let data = unsafe { guard::bytes(bytes.cast(), len, "bytes") }?;
        let name = if name.is_null() && name_len == 0 {
            PathBuf::from("<memory>")
        } else {
            // SAFETY: `name` points to `name_len` readable bytes (the caller's
            // promise).
            unsafe { guard::path(name, name_len, "name") }?
        };
        let opened = Bundle::from_bytes(data, &name)?;
        e.add_bundle(opened, out)
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Write how many behaviours a bundle holds to `*count`. Control thread.
///
/// # Safety
/// `engine` as for every control call; `count` points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_bundle_behavior_count(
    engine: *mut AnimaudioEngine,
    bundle: AnimaudioBundle,
    count: *mut usize,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `count` is writable when not null (the caller's promise).
        let out = unsafe { guard::out(count, "count") }?;
        out.write(e.bundle(bundle)?.names.len());
        Ok(())
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Write the name of behaviour `index` (0 to count − 1, in the bundle's order) to
/// `*name` (UTF-8, NUL-terminated, owned by the engine: valid until it is
/// destroyed) and its length in bytes, without the NUL, to `*name_len`. Pass it to
/// `animaudio_load_bundle_behavior`. Returns `ANIMAUDIO_ERROR_LENGTH` for an index
/// out of range. Control thread.
///
/// # Safety
/// `engine` as for every control call; `name` points to a writable
/// `const char *`, `name_len` to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_bundle_behavior_name(
    engine: *mut AnimaudioEngine,
    bundle: AnimaudioBundle,
    index: usize,
    name: *mut *const c_char,
    name_len: *mut usize,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        // SAFETY: `name` is writable when not null (the caller's promise).
        let name_out = unsafe { guard::out(name, "name") }?;
        // SAFETY: `name_len` is writable when not null (the caller's promise).
        let len_out = unsafe { guard::out(name_len, "name_len") }?;
        let open = e.bundle(bundle)?;
        let Some(n) = open.names.get(index) else {
            return Err(Failure::new(
                ANIMAUDIO_ERROR_LENGTH,
                format!(
                    "{}: behaviour index {index} is out of range (it holds {})",
                    open.bundle.path().display(),
                    open.names.len()
                ),
            ));
        };
        name_out.write(n.as_ptr());
        len_out.write(n.as_bytes().len());
        Ok(())
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Load behaviour `name` (`name_len` bytes) of a bundle as a program: compiled at
/// the engine's rate and quality (its clips play at the ratio of their rate to the
/// engine's), its clips kept in their codec and decoded as they play, without
/// allocating. Writes its handle to `*program`; from there it is a program like
/// one from a behaviour file (`animaudio_param_id`, `animaudio_start`, ...).
/// `priority` is the default for its instances. The program keeps what it plays
/// of the bundle: it still plays after `animaudio_bundle_close`. Control thread;
/// allocates. The same as `animaudio_load_bundle_behavior_with` and
/// `ANIMAUDIO_DECODING_STREAMING`.
///
/// Returns `ANIMAUDIO_ERROR_UNKNOWN_NAME` (the message lists the behaviours the
/// bundle holds), `ANIMAUDIO_ERROR_INVALID_BEHAVIOR` if it does not compile (its
/// problems named by the file it was exported from),
/// `ANIMAUDIO_ERROR_STALE_HANDLE` for a bundle handle that is not this engine's
/// or was closed.
///
/// # Safety
/// `engine` as for every control call; `name` points to `name_len` readable
/// bytes; `program` to a writable `AnimaudioProgram`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_load_bundle_behavior(
    engine: *mut AnimaudioEngine,
    bundle: AnimaudioBundle,
    name: *const c_char,
    name_len: usize,
    priority: u8,
    program: *mut AnimaudioProgram,
) -> AnimaudioStatus {
    // SAFETY: the caller's promises, as stated above, passed on unchanged.
    unsafe {
        animaudio_load_bundle_behavior_with(
            engine,
            bundle,
            name,
            name_len,
            priority,
            ANIMAUDIO_DECODING_STREAMING,
            program,
        )
    }
}

/// `animaudio_load_bundle_behavior`, choosing how the program keeps its clips:
/// `ANIMAUDIO_DECODING_STREAMING` (in their codec, decoded as they play) or
/// `ANIMAUDIO_DECODING_UP_FRONT` (decoded to float now: the same output bit for
/// bit, cheaper to play, four bytes per sample; for a burst whose many
/// overlapping particles would each decode the same clip). Control thread;
/// allocates (and decodes, for `UP_FRONT`).
///
/// Returns what `animaudio_load_bundle_behavior` returns, and
/// `ANIMAUDIO_ERROR_INVALID_ARGUMENT` for a `decoding` that is not one of the
/// `ANIMAUDIO_DECODING_` values.
///
/// # Safety
/// As for `animaudio_load_bundle_behavior`.
#[no_mangle]
pub unsafe extern "C" fn animaudio_load_bundle_behavior_with(
    engine: *mut AnimaudioEngine,
    bundle: AnimaudioBundle,
    name: *const c_char,
    name_len: usize,
    priority: u8,
    decoding: AnimaudioDecoding,
    program: *mut AnimaudioProgram,
) -> AnimaudioStatus {
    let body = |e: &mut AnimaudioEngine| {
        let decoding = match decoding {
            ANIMAUDIO_DECODING_STREAMING => ClipDecoding::Streaming,
            ANIMAUDIO_DECODING_UP_FRONT => ClipDecoding::UpFront,
            _ => {
                return Err(Failure::new(
                    ANIMAUDIO_ERROR_INVALID_ARGUMENT,
                    format!("decoding {decoding} is not one of the ANIMAUDIO_DECODING_ values"),
                ))
            }
        };
        // SAFETY: `name` points to `name_len` readable bytes (the caller's promise).
        let name = unsafe { guard::text(name, name_len, "name") }?;
        // A clone shares the payload (an `Arc`) and copies only the index, so
        // that `e` is free for the load below.
        let b = e.bundle(bundle)?.bundle.clone();
        // SAFETY: `program` is writable when not null (the caller's promise).
        unsafe {
            e.add_program(priority, program, |o| {
                Ok(b.program_with(name, o.quality, o.sample_rate, decoding)?)
            })
        }
    };
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, body) }
}

/// Close a bundle: the engine lets go of it (its bytes, its index, the names
/// `animaudio_bundle_behavior_name` gave) and its handle becomes stale. Programs
/// loaded from it keep the clips they play and play on; their memory is freed
/// with the engine. Control thread.
///
/// Returns `ANIMAUDIO_ERROR_STALE_HANDLE` for a handle that is not this engine's
/// or is already closed.
///
/// # Safety
/// `engine` as for every control call.
#[no_mangle]
pub unsafe extern "C" fn animaudio_bundle_close(
    engine: *mut AnimaudioEngine,
    bundle: AnimaudioBundle,
) -> AnimaudioStatus {
    // SAFETY: `engine` is null or live and used by this thread alone (the
    // caller's promise, as stated above).
    unsafe { with_engine(engine, |e| e.close_bundle(bundle)) }
}
