//! How many bytes of what remotes send may be held in memory at once. Records and manifests
//! are read whole before they are checked; each read takes its bound from [`METADATA`]
//! first and gives it back when its bytes are parsed, so however many transfers are in
//! flight (and however hostile the remote), they hold at most the budget between them.
//! Blobs are streamed to files and take nothing.

use std::sync::{Condvar, Mutex, PoisonError};

/// Bytes of records and manifests held at once, across every transfer of this process: room
/// for 4 of the largest manifests, or every one of 256 transfers' records.
pub(super) static METADATA: Budget = Budget::new(256 << 20);

/// A number of bytes shared by the threads that take from it.
pub(super) struct Budget {
    left: Mutex<u64>,
    returned: Condvar,
    total: u64,
}

/// Bytes taken from a [`Budget`], given back when dropped.
pub(super) struct Permit<'a> {
    budget: &'a Budget,
    bytes: u64,
}

impl Budget {
    const fn new(total: u64) -> Budget {
        Budget {
            left: Mutex::new(total),
            returned: Condvar::new(),
            total,
        }
    }

    /// Takes `bytes` (at most the whole budget), waiting until they are free. A thread holds
    /// one permit at a time, so waiting cannot deadlock.
    pub(super) fn take(&self, bytes: u64) -> Permit<'_> {
        let bytes = bytes.min(self.total);
        let mut left = self.left.lock().unwrap_or_else(PoisonError::into_inner);
        while *left < bytes {
            left = self
                .returned
                .wait(left)
                .unwrap_or_else(PoisonError::into_inner);
        }
        *left -= bytes;
        Permit {
            budget: self,
            bytes,
        }
    }
}

impl Drop for Permit<'_> {
    fn drop(&mut self) {
        *self
            .budget
            .left
            .lock()
            .unwrap_or_else(PoisonError::into_inner) += self.bytes;
        self.budget.returned.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takers_wait_for_bytes_given_back() {
        static B: Budget = Budget::new(100);
        let a = B.take(60);
        let done = std::sync::atomic::AtomicBool::new(false);
        std::thread::scope(|s| {
            s.spawn(|| {
                let _b = B.take(60);
                done.store(true, std::sync::atomic::Ordering::SeqCst);
            });
            std::thread::sleep(std::time::Duration::from_millis(50));
            assert!(
                !done.load(std::sync::atomic::Ordering::SeqCst),
                "took more than the budget"
            );
            drop(a);
        });
        assert!(done.load(std::sync::atomic::Ordering::SeqCst));
        assert_eq!(*B.left.lock().unwrap(), 100);
        // A request above the whole budget takes all of it rather than waiting forever.
        drop(B.take(1000));
    }
}
