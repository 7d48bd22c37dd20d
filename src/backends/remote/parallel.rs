//! Requests in flight at once: a bounded set of threads working through a list.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// `f` applied to each item by at most `n` threads, results in the items' order. Once an
/// item's result is `Err`, items not yet started are skipped (their slot holds `None`).
pub(crate) fn each<T: Sync, R: Send, E: Send>(
    items: &[T],
    n: usize,
    f: impl Fn(&T) -> Result<R, E> + Sync,
) -> Vec<Option<Result<R, E>>> {
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let work = || {
        let mut done = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= items.len() || failed.load(Ordering::Relaxed) {
                return done;
            }
            let r = f(&items[i]);
            if r.is_err() {
                failed.store(true, Ordering::Relaxed);
            }
            done.push((i, r));
        }
    };
    let threads = n.clamp(1, items.len().max(1));
    let mut out: Vec<Option<Result<R, E>>> = items.iter().map(|_| None).collect();
    let parts: Vec<Vec<(usize, Result<R, E>)>> = if threads == 1 {
        vec![work()]
    } else {
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads).map(|_| s.spawn(work)).collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a transfer thread panicked"))
                .collect()
        })
    };
    for (i, r) in parts.into_iter().flatten() {
        out[i] = Some(r);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_once_in_order_and_a_failure_stops_new_work() {
        let items: Vec<u32> = (0..100).collect();
        let doubled = each(&items, 8, |&i| Ok::<u32, ()>(i * 2));
        let got: Vec<u32> = doubled.into_iter().map(|r| r.unwrap().unwrap()).collect();
        assert_eq!(got, (0..100).map(|i| i * 2).collect::<Vec<_>>());
        let one = each(&items, 1, |&i| if i == 3 { Err(i) } else { Ok(i) });
        assert_eq!(one[3], Some(Err(3)));
        assert!(one[4..].iter().all(Option::is_none), "work after a failure");
        assert!(each(&[] as &[u32], 4, |_| Ok::<(), ()>(())).is_empty());
    }
}
