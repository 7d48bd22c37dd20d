//! Slot admission, the one rule the scheduler runs by and the plan's wall estimate plays
//! out: an instance takes its threads' worth of the `--jobs` slots (at least one, at most
//! all of them) and, if it asks, the one GPU; it starts only when both are free, and the
//! first ready instance in the queue's order that fits is the one that starts.

use crate::engine::ready::ReadyQueue;
use crate::engine::stage::Resources;

/// What one started instance holds, to give back when it ends.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Held {
    slots: usize,
    gpu: bool,
}

/// The slots of a run: `jobs` thread slots and one GPU.
#[derive(Debug)]
pub(crate) struct Slots {
    jobs: usize,
    free: usize,
    gpu_free: bool,
}

impl Slots {
    pub(crate) fn new(jobs: usize) -> Slots {
        let jobs = jobs.max(1);
        Slots {
            jobs,
            free: jobs,
            gpu_free: true,
        }
    }

    /// The thread slots an instance with `r` takes (clamped to the run's).
    pub(crate) fn need(&self, r: &Resources) -> usize {
        r.threads.clamp(1, self.jobs)
    }

    /// Whether any thread slot is free: every instance takes one, so with none nothing
    /// starts and the ready queue (which may hold a whole sweep) need not be scanned.
    pub(crate) fn any_free(&self) -> bool {
        self.free > 0
    }

    fn fits(&self, r: &Resources) -> bool {
        self.need(r) <= self.free && (!r.gpu || self.gpu_free)
    }

    /// The first instance of `ready` (after `after`, in its order) whose resources
    /// (`resources(i)`) fit now, taken out of the queue with its slots held.
    pub(crate) fn admit_next(
        &mut self,
        ready: &mut ReadyQueue,
        after: Option<usize>,
        resources: impl Fn(usize) -> Resources,
    ) -> Option<(usize, Held)> {
        let mut pick = ready.next_after(after);
        while let Some(i) = pick {
            let r = resources(i);
            if self.fits(&r) {
                ready.remove(i);
                let held = Held {
                    slots: self.need(&r),
                    gpu: r.gpu,
                };
                self.free -= held.slots;
                self.gpu_free &= !held.gpu;
                return Some((i, held));
            }
            pick = ready.next_after(Some(i));
        }
        None
    }

    /// Gives back what an ended instance held.
    pub(crate) fn release(&mut self, held: Held) {
        self.free += held.slots;
        self.gpu_free |= held.gpu;
    }

    /// The thread slots `held` took.
    pub(crate) fn slots_of(held: Held) -> usize {
        held.slots
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn res(threads: usize, gpu: bool) -> Resources {
        Resources {
            threads,
            gpu,
            ..Resources::default()
        }
    }

    /// Four independent instances, in order: 0 and 1 ask for the GPU, 2 for three threads,
    /// 3 for one.
    #[test]
    fn the_first_that_fits_starts_and_what_it_holds_comes_back() {
        let asks = [res(1, true), res(1, true), res(3, false), res(1, false)];
        let mut ready = ReadyQueue::new(&vec![Vec::new(); 4], &[1; 4]);
        for i in 0..4 {
            ready.insert(i);
        }
        let mut slots = Slots::new(2);
        let (a, held_a) = slots.admit_next(&mut ready, None, |i| asks[i]).unwrap();
        assert_eq!(a, 0);
        // 1 waits for the GPU; 2 takes both slots (clamped from 3) but only one is free,
        // so 3 starts.
        let (b, held_b) = slots.admit_next(&mut ready, Some(a), |i| asks[i]).unwrap();
        assert_eq!(b, 3);
        assert!(!slots.any_free());
        assert!(slots.admit_next(&mut ready, None, |i| asks[i]).is_none());
        slots.release(held_b);
        assert!(
            slots.admit_next(&mut ready, None, |i| asks[i]).is_none(),
            "2 needs both"
        );
        slots.release(held_a);
        // Both free, the GPU too: 1 comes first in the queue's order.
        let (c, held_c) = slots.admit_next(&mut ready, None, |i| asks[i]).unwrap();
        assert_eq!(c, 1);
        assert_eq!(Slots::slots_of(held_c), 1);
        slots.release(held_c);
        let (d, held_d) = slots.admit_next(&mut ready, None, |i| asks[i]).unwrap();
        assert_eq!((d, Slots::slots_of(held_d)), (2, 2));
    }
}
