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
