//! The order in which ready instances take free slots: the one heading the longest chain of
//! work still to come first (highest level first, as in list scheduling), file order among
//! equals. A chain is as long as the time its instances ask for (`resources: time`, else a
//! minute each): a pipeline's own word on what is long, before any run has been timed. An
//! instance that long work waits behind — an error-model fit (20 minutes asked) with a risk
//! solve and the report after it — starts before ten-minute closed loops with only the
//! report after them, so it does not end the run alone on one core while the other idles.

use std::cmp::Reverse;
use std::collections::BTreeSet;
use std::ops::Bound;

use crate::engine::pipeline::Pipeline;

/// Ready instances, highest level first.
pub(crate) struct ReadyQueue {
    /// Per instance: the weight of the heaviest chain from it to a sink, itself included.
    level: Vec<u64>,
    set: BTreeSet<(Reverse<u64>, usize)>,
}

/// What an instance that asks for no time weighs in a chain, seconds.
const UNTIMED_S: u64 = 60;

impl ReadyQueue {
    /// An empty queue for the instances of `pipeline`, whose consumers are `consumers`:
    /// each weighs the time it asks for.
    pub(crate) fn of(pipeline: &Pipeline, consumers: &[Vec<usize>]) -> ReadyQueue {
        let weight: Vec<u64> = pipeline
            .instances
            .iter()
            .map(|i| i.resources.time_s.unwrap_or(UNTIMED_S))
            .collect();
        ReadyQueue::new(consumers, &weight)
    }

    /// An empty queue for instances whose consumers are `consumers` and whose weights
    /// (seconds) are `weight` (instances in dependency order: every consumer comes after
    /// what it reads).
    pub(super) fn new(consumers: &[Vec<usize>], weight: &[u64]) -> ReadyQueue {
        let mut level = weight.to_vec();
        for i in (0..consumers.len()).rev() {
            let after = consumers[i].iter().map(|&c| level[c]).max().unwrap_or(0);
            level[i] = weight[i].saturating_add(after);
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
        let from = after.map_or(Bound::Unbounded, |a| {
            Bound::Excluded((Reverse(self.level[a]), a))
        });
        let mut rest = self.set.range((from, Bound::Unbounded));
        rest.next().map(|&(_, i)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain(q: &ReadyQueue) -> Vec<usize> {
        let mut order = Vec::new();
        let mut after = None;
        while let Some(i) = q.next_after(after) {
            order.push(i);
            after = Some(i);
        }
        order
    }

    #[test]
    fn the_head_of_the_longest_chain_goes_first_then_file_order() {
        // 0 → 1 → 2 → 3 (a chain of four), and 4 → 3, 5 alone; all untimed.
        let consumers = vec![vec![1], vec![2], vec![3], vec![], vec![3], vec![]];
        let mut q = ReadyQueue::new(&consumers, &[UNTIMED_S; 6]);
        for i in [5, 4, 2, 0] {
            q.insert(i);
        }
        assert_eq!(drain(&q), vec![0, 2, 4, 5], "levels 4, 2, 2, 1 minutes");
        q.remove(2);
        assert_eq!(
            q.next_after(Some(0)),
            Some(4),
            "a removed instance is skipped"
        );
        assert_eq!(q.next_after(Some(5)), None);
    }

    #[test]
    fn a_chain_is_as_long_as_the_time_it_asks_for() {
        // Two loops (600 s) and a fit (1200 s), each with a report (untimed) after it: the
        // fit goes first though it comes last in the file.
        let consumers = vec![vec![3], vec![3], vec![3], vec![]];
        let mut q = ReadyQueue::new(&consumers, &[600, 600, 1200, UNTIMED_S]);
        for i in 0..3 {
            q.insert(i);
        }
        assert_eq!(drain(&q), vec![2, 0, 1]);
    }
}
