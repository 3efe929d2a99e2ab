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

/// `f` over `items`, results in the items' order, but started costliest first
/// (by `cost`, an estimate; ties in item order), each thread taking the next one
/// as it becomes free. When the items' costs differ a lot (an export's clips:
/// a 10 s stereo loop next to a 50 ms click), the last ones to start are then the
/// small ones, and no thread is left finishing a long one while the others wait:
/// greedy list scheduling, longest processing time first (Graham, 1969), which
/// ends within 4/3 of the best possible. Without `parallel`, in item order.
pub(crate) fn par_map_costliest_first<T: Sync, R: Send>(
    items: &[T],
    cost: impl Fn(&T) -> u64,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    #[cfg(feature = "parallel")]
    {
        use std::sync::atomic::{AtomicUsize, Ordering};
        use std::sync::Mutex;
        let mut order: Vec<usize> = (0..items.len()).collect();
        order.sort_by_key(|&i| std::cmp::Reverse(cost(&items[i])));
        let next = AtomicUsize::new(0);
        let slots: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
        let work = || {
            while let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                let r = f(&items[i]);
                *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
            }
        };
        // One taker per thread of the pool (the calling thread is one of them
        // while it waits for the scope).
        rayon::scope(|s| {
            for _ in 1..rayon::current_num_threads().min(items.len()) {
                s.spawn(|_| work());
            }
            work();
        });
        slots
            .into_iter()
            .map(|m| {
                m.into_inner()
                    .unwrap_or_else(|e| e.into_inner())
                    .expect("every item taken")
            })
            .collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        let _ = cost;
        items.iter().map(f).collect()
    }
}

/// `a` and `b`, on two threads where the pool has them (`a` first on this one);
/// without `parallel`, `a` then `b`.
pub(crate) fn join<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    #[cfg(feature = "parallel")]
    {
        rayon::join(a, b)
    }
    #[cfg(not(feature = "parallel"))]
    {
        let a = a();
        (a, b())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn costliest_first_keeps_the_items_order_in_its_results() {
        // Costs out of order, so a result put back in the order it was taken
        // would come back shuffled.
        let items: Vec<u64> = vec![3, 90, 1, 50, 50, 7, 0, 200];
        let out = par_map_costliest_first(&items, |&c| c, |&c| c * 10 + 1);
        assert_eq!(out, vec![31, 901, 11, 501, 501, 71, 1, 2001]);
        assert!(par_map_costliest_first(&[] as &[u64], |&c| c, |&c| c).is_empty());
    }

    #[cfg(feature = "parallel")]
    #[test]
    fn costliest_first_starts_the_costliest_item_first_on_one_thread() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let started = std::sync::Mutex::new(Vec::new());
        let items: Vec<u64> = vec![3, 90, 1, 50, 7];
        pool.install(|| {
            par_map_costliest_first(&items, |&c| c, |&c| started.lock().unwrap().push(c));
        });
        assert_eq!(started.into_inner().unwrap(), vec![90, 50, 7, 3, 1]);
    }

    #[test]
    fn join_gives_both_results() {
        let (a, b) = join(|| 2 + 2, || "four");
        assert_eq!((a, b), (4, "four"));
    }
}
