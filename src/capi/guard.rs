//! What every control-thread entry point shares: the thread-local last-error
//! message, catching panics, and reading arguments from C.

use std::cell::RefCell;
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::behavior::BehaviorError;
use crate::bundle::{BundleError, BundleFileError};
use crate::engine::EngineError;
use crate::param::ParamError;

use super::*;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// The calling thread's last error message (valid until it is replaced).
pub(super) fn last_error() -> *const c_char {
    LAST_ERROR
        .try_with(|m| m.borrow().as_ptr())
        .unwrap_or(c"".as_ptr())
}

fn set_last_error(message: &str) {
    let text = CString::new(message.replace('\0', "\u{fffd}")).unwrap_or_default();
    let _ = LAST_ERROR.try_with(|m| *m.borrow_mut() = text);
}

/// Why a call failed: its code and the message for `animaudio_last_error`.
#[derive(Debug)]
pub(super) struct Failure {
    pub(super) status: AnimaudioStatus,
    pub(super) message: String,
}

impl Failure {
    pub(super) fn new(status: AnimaudioStatus, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }

    pub(super) fn null(what: &str) -> Self {
        Self::new(
            ANIMAUDIO_ERROR_NULL_POINTER,
            format!("{what} is a null pointer"),
        )
    }

    pub(super) fn stale(what: &str) -> Self {
        Self::new(
            ANIMAUDIO_ERROR_STALE_HANDLE,
            format!("the {what} handle is stale (finished, from another engine, or never issued)"),
        )
    }
}

impl From<EngineError> for Failure {
    fn from(e: EngineError) -> Self {
        let status = match &e {
            EngineError::QueueFull(_) => ANIMAUDIO_ERROR_QUEUE_FULL,
            EngineError::StaleHandle => ANIMAUDIO_ERROR_STALE_HANDLE,
            EngineError::TooManyInstances(_) => ANIMAUDIO_ERROR_TOO_MANY_INSTANCES,
            EngineError::SampleRate { .. } => ANIMAUDIO_ERROR_INVALID_ARGUMENT,
            EngineError::Param(p) => return p.clone().into(),
            EngineError::Value { .. } => ANIMAUDIO_ERROR_INVALID_VALUE,
        };
        Self::new(status, e.to_string())
    }
}

impl From<ParamError> for Failure {
    fn from(e: ParamError) -> Self {
        let status = match &e {
            ParamError::NotFinite { .. } => ANIMAUDIO_ERROR_INVALID_VALUE,
            ParamError::Unknown { .. }
            | ParamError::UnknownTrigger { .. }
            | ParamError::UnknownValue { .. } => ANIMAUDIO_ERROR_UNKNOWN_NAME,
            ParamError::Automation(_) => ANIMAUDIO_ERROR_INVALID_ARGUMENT,
        };
        Self::new(status, e.to_string())
    }
}

impl From<BehaviorError> for Failure {
    fn from(e: BehaviorError) -> Self {
        let status = match &e {
            BehaviorError::Read { .. } => ANIMAUDIO_ERROR_IO,
            BehaviorError::Invalid(_) => ANIMAUDIO_ERROR_INVALID_BEHAVIOR,
        };
        Self::new(status, e.to_string())
    }
}

impl From<BundleFileError> for Failure {
    fn from(e: BundleFileError) -> Self {
        let status = match &e.error {
            BundleError::Io(_) => ANIMAUDIO_ERROR_IO,
            BundleError::Version { .. } => ANIMAUDIO_ERROR_BUNDLE_VERSION,
            BundleError::NotABundle
            | BundleError::Checksum { .. }
            | BundleError::Corrupt(_)
            | BundleError::TooLarge(_) => ANIMAUDIO_ERROR_INVALID_BUNDLE,
            BundleError::UnknownBehaviour { .. } | BundleError::UnknownScene { .. } => {
                ANIMAUDIO_ERROR_UNKNOWN_NAME
            }
            BundleError::Behaviour(_) => ANIMAUDIO_ERROR_INVALID_BEHAVIOR,
        };
        // The message starts with the bundle's path (or the name given for bytes
        // in memory), then says what is wrong.
        Self::new(status, e.to_string())
    }
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> &str {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s
    } else {
        "(no message)"
    }
}

/// Run a control-thread entry point's body: no panic escapes, and a failure leaves
/// its message for `animaudio_last_error`.
pub(super) fn guard(body: impl FnOnce() -> Result<(), Failure>) -> AnimaudioStatus {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => ANIMAUDIO_OK,
        Ok(Err(f)) => {
            set_last_error(&f.message);
            f.status
        }
        Err(payload) => {
            set_last_error(&format!(
                "internal error in animaudio (a bug; please report it): {}",
                panic_text(&*payload)
            ));
            ANIMAUDIO_ERROR_PANIC
        }
    }
}

/// Check an out-parameter.
///
/// # Safety
/// When not null and aligned, `ptr` points to memory writable for one `T`.
pub(super) unsafe fn out<'a, T>(
    ptr: *mut T,
    what: &str,
) -> Result<&'a mut std::mem::MaybeUninit<T>, Failure> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    if !ptr.is_aligned() {
        return Err(Failure::new(
            ANIMAUDIO_ERROR_MISALIGNED,
            format!("{what} is not aligned"),
        ));
    }
    // SAFETY: non-null and aligned; the caller promises (in the header) that an
    // out-parameter points to writable memory for one `T`. `MaybeUninit` makes no
    // claim about what is there now.
    Ok(unsafe { &mut *ptr.cast::<std::mem::MaybeUninit<T>>() })
}

/// The bytes of a (pointer, length) argument.
///
/// # Safety
/// When not null, `ptr` points to `len` readable bytes that stay unchanged during
/// the call.
pub(super) unsafe fn bytes<'a>(
    ptr: *const c_char,
    len: usize,
    what: &str,
) -> Result<&'a [u8], Failure> {
    if ptr.is_null() {
        return Err(Failure::null(what));
    }
    if len > isize::MAX as usize {
        return Err(Failure::new(
            ANIMAUDIO_ERROR_LENGTH,
            format!("{what}: a length of {len} bytes is out of range"),
        ));
    }
    // SAFETY: non-null, `len` ≤ isize::MAX, and the caller guarantees `len`
    // readable bytes (u8 has no alignment requirement).
    Ok(unsafe { std::slice::from_raw_parts(ptr.cast::<u8>(), len) })
}

/// A UTF-8 string argument.
///
/// # Safety
/// As [`bytes`].
pub(super) unsafe fn text<'a>(
    ptr: *const c_char,
    len: usize,
    what: &str,
) -> Result<&'a str, Failure> {
    // SAFETY: forwarded from the caller.
    let b = unsafe { bytes(ptr, len, what) }?;
    std::str::from_utf8(b).map_err(|e| {
        Failure::new(
            ANIMAUDIO_ERROR_INVALID_ARGUMENT,
            format!("{what} is not UTF-8: {e}"),
        )
    })
}

/// A path argument: any bytes on Unix, UTF-8 elsewhere.
///
/// # Safety
/// As [`bytes`].
pub(super) unsafe fn path(ptr: *const c_char, len: usize, what: &str) -> Result<PathBuf, Failure> {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        // SAFETY: forwarded from the caller.
        let b = unsafe { bytes(ptr, len, what) }?;
        Ok(PathBuf::from(std::ffi::OsStr::from_bytes(b)))
    }
    #[cfg(not(unix))]
    {
        // SAFETY: forwarded from the caller.
        Ok(PathBuf::from(unsafe { text(ptr, len, what) }?))
    }
}

#[cfg(test)]
mod tests {
    use std::ffi::CStr;

    use super::*;

    fn last() -> String {
        // SAFETY: `last_error` points to this thread's NUL-terminated message.
        unsafe { CStr::from_ptr(last_error()) }
            .to_string_lossy()
            .into_owned()
    }

    /// A C caller that gets `ANIMAUDIO_ERROR_PANIC` reads what went wrong from
    /// `animaudio_last_error`: the panic's own message, whether it was a literal
    /// (`&str`) or formatted (`String`), and a placeholder for any other payload.
    #[test]
    fn a_caught_panic_leaves_its_message_for_the_caller() {
        let prefix = "internal error in animaudio (a bug; please report it): ";
        let literal = guard(|| panic!("the literal reason"));
        assert_eq!(literal, ANIMAUDIO_ERROR_PANIC);
        assert_eq!(last(), format!("{prefix}the literal reason"));
        let n = 7;
        let formatted = guard(|| panic!("formatted reason {n}"));
        assert_eq!(formatted, ANIMAUDIO_ERROR_PANIC);
        assert_eq!(last(), format!("{prefix}formatted reason 7"));
        let other = guard(|| std::panic::panic_any(42u8));
        assert_eq!(other, ANIMAUDIO_ERROR_PANIC);
        assert_eq!(last(), format!("{prefix}(no message)"));
        // A failure that is not a panic keeps its own message.
        let failed = guard(|| Err(Failure::null("out")));
        assert_eq!(failed, ANIMAUDIO_ERROR_NULL_POINTER);
        assert_eq!(last(), "out is a null pointer");
    }
}
