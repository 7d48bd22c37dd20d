//! The order in which ready instances take free slots: the one heading the longest chain of
//! instances still to come first (highest level first, as in Hu's list scheduling), file
//! order among equals. An instance that many others wait behind — a detector whose error
//! model, refit and report follow — starts before one with only a report after it, so the
//! long chains do not end the run on one core while the other idles.

use std::cmp::Reverse;
use std::collections::BTreeSet;

/// Ready instances, highest level first.
pub(crate) struct ReadyQueue {
    /// Per instance: how many instances the longest chain from it to a sink holds, itself
    /// included.
    level: Vec<usize>,
    set: BTreeSet<(Reverse<usize>, usize)>,
}

impl ReadyQueue {
    /// An empty queue for instances whose consumers are `consumers` (instances in
    /// dependency order: every consumer comes after what it reads).
    pub(crate) fn new(consumers: &[Vec<usize>]) -> ReadyQueue {
        let mut level = vec![1; consumers.len()];
        for i in (0..consumers.len()).rev() {
            level[i] = 1 + consumers[i].iter().map(|&c| level[c]).max().unwrap_or(0);
        }
        ReadyQueue {
            level,
            set: BTreeSet::new(),
        }
    }

    pub(crate) fn insert(&mut self, i: usize) {
        self.set.insert((Reverse(self.level[i]), i));
    }

    pub(crate) fn remove(&mut self, i: usize) {
        self.set.remove(&(Reverse(self.level[i]), i));
    }

    /// The first ready instance after `after` in the queue's order (from the start: `None`).
    pub(crate) fn next_after(&self, after: Option<usize>) -> Option<usize> {
        let mut rest = match after {
            None => self.set.range(..),
            Some(a) => {
                let start = (Reverse(self.level[a]), a);
                let mut r = self.set.range(start..);
                // `after` itself, when it is still queued (it did not fit).
                if r.clone().next() == Some(&start) {
                    r.next();
                }
                r
            }
        };
        rest.next().map(|&(_, i)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_head_of_the_longest_chain_goes_first_then_file_order() {
        // 0 → 1 → 2 → 3 (a chain of four), and 4 → 3, 5 alone.
        let consumers = vec![vec![1], vec![2], vec![3], vec![], vec![3], vec![]];
        let mut q = ReadyQueue::new(&consumers);
        for i in [5, 4, 2, 0] {
            q.insert(i);
        }
        let mut order = Vec::new();
        let mut after = None;
        while let Some(i) = q.next_after(after) {
            order.push(i);
            after = Some(i);
        }
        assert_eq!(order, vec![0, 2, 4, 5], "levels 4, 2, 2, 1");
        q.remove(2);
        assert_eq!(
            q.next_after(Some(0)),
            Some(4),
            "a removed instance is skipped"
        );
        assert_eq!(q.next_after(Some(5)), None);
    }
}
