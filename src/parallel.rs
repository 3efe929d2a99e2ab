//! Batch work on every core: with the `parallel` feature (rayon), items run on
//! the current thread pool (an export's, or rayon's global one); without it, one
//! after another. Either way the results come back in the items' order, and each
//! item's result is the same, so the output does not depend on the thread count.
//! Control side only (compile time, export): never on the audio path.

/// `f` over `items`, in order.
pub(crate) fn par_map<T: Send, R: Send>(items: Vec<T>, f: impl Fn(T) -> R + Sync + Send) -> Vec<R> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        items.into_par_iter().map(f).collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        items.into_iter().map(f).collect()
    }
}
