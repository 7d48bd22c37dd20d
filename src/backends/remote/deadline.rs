//! How long an HTTP remote (`http`, `s3`) may take before it counts as down: deadlines for
//! each phase of a request, not a timeout per read, so a server that accepts and never
//! answers, or drips a byte a second, costs seconds. A run gives up on a remote after its
//! first failure (`RemoteUse`), so a dead server costs one deadline, then local compute.
//!
//! | phase | deadline |
//! |---|---|
//! | connect | [`CONNECT`] |
//! | the request's headers sent, and the response's headers received | [`FIRST_BYTE`] each |
//! | a body, either way | [`BODY_START`] + its size at [`FLOOR`] bytes a second |
//! | any one read or write | [`STALL`] |

use std::io::{self, Read};
use std::time::{Duration, Instant};

/// To connect (and, with `https`, to finish the handshake).
pub(super) const CONNECT: Duration = Duration::from_secs(3);
/// To send a request's headers, and to receive a response's headers once the request is sent.
pub(super) const FIRST_BYTE: Duration = Duration::from_secs(5);
/// Silence in the middle of a transfer.
pub(super) const STALL: Duration = Duration::from_secs(5);
/// What a body is given beyond its size at [`FLOOR`].
pub(super) const BODY_START: Duration = Duration::from_secs(4);
/// The slowest transfer taken, in bytes a second: the largest record (3.3 MiB) then takes
/// at most 7.3 s, however large a `Content-Length` a server claims.
pub(super) const FLOOR: u64 = 1 << 20;

/// How long a body of `bytes` may take.
pub(super) fn for_body(bytes: u64) -> Duration {
    BODY_START + Duration::from_millis(bytes.saturating_mul(1000) / FLOOR)
}

/// A response body read within [`for_body`] of its expected size: a read after the deadline
/// fails (`TimedOut`), so a server that keeps sending a byte now and then cannot hold a read.
pub(super) struct Deadline<R> {
    inner: R,
    until: Instant,
    budget: Duration,
}

impl<R: Read> Deadline<R> {
    /// `inner`, expected to hold `bytes`, from now on.
    pub(super) fn new(inner: R, bytes: u64) -> Deadline<R> {
        let budget = for_body(bytes);
        Deadline {
            inner,
            until: Instant::now() + budget,
            budget,
        }
    }
}

impl<R: Read> Read for Deadline<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if Instant::now() > self.until {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                format!(
                    "the body took longer than {:.1} s (slower than {} MiB/s)",
                    self.budget.as_secs_f64(),
                    FLOOR >> 20
                ),
            ));
        }
        self.inner.read(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A body that gives one byte per read, each read taking `each`.
    struct Drip(Duration);

    impl Read for Drip {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            std::thread::sleep(self.0);
            buf[0] = b'x';
            Ok(1)
        }
    }

    #[test]
    fn a_body_that_drips_fails_at_its_deadline() {
        assert_eq!(for_body(0), BODY_START);
        assert_eq!(for_body(FLOOR * 10), BODY_START + Duration::from_secs(10));
        let mut r = Deadline::new(Drip(Duration::from_millis(5)), 0);
        r.until = Instant::now() + Duration::from_millis(50);
        let mut sink = Vec::new();
        let e = io::copy(&mut r, &mut sink).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::TimedOut);
        assert!((3..=12).contains(&sink.len()), "{}", sink.len());
    }
}
