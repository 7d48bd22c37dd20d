//! The wall time a plan would take at `--jobs N`: the local scheduler's own policy (the
//! first ready instance in its queue's order — the longest chains first — whose thread
//! slots and GPU are free: [`Slots`]) played out on the estimated durations, so dependencies and slot
//! limits count, not just the sum of stage times. Cached instances take no time; an
//! instance without an estimate counts as none (the plan says how many have none).

use crate::engine::pipeline::Pipeline;
use crate::engine::plan::{Plan, PlanStatus};
use crate::engine::ready::ReadyQueue;
use crate::engine::slots::{Held, Slots};

/// Simulated seconds from start to the last instance's end, running `plan` with `jobs` slots.
pub fn wall_estimate(pipeline: &Pipeline, plan: &Plan, jobs: usize) -> f64 {
    let n = pipeline.instances.len();
    let cost: Vec<f64> = plan
        .entries
        .iter()
        .map(|e| match e.status {
            PlanStatus::Cached | PlanStatus::WillPull => 0.0,
            PlanStatus::WillRun | PlanStatus::Waiting => e.estimate_s.unwrap_or(0.0),
        })
        .collect();
    let mut waiting: Vec<usize> = pipeline.instances.iter().map(|i| i.deps().len()).collect();
    let mut readers: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, inst) in pipeline.instances.iter().enumerate() {
        for d in inst.deps() {
            readers[d].push(i);
        }
    }
    let mut ready = ReadyQueue::of(pipeline, &readers);
    for i in (0..n).filter(|&i| waiting[i] == 0) {
        ready.insert(i);
    }
    // (end time, instance, what it holds) of what runs.
    let mut running: Vec<(f64, usize, Held)> = Vec::new();
    let (mut now, mut slots) = (0.0f64, Slots::new(jobs));
    loop {
        while slots.any_free() {
            let Some((i, held)) =
                slots.admit_next(&mut ready, None, |i| pipeline.instances[i].resources)
            else {
                break;
            };
            running.push((now + cost[i], i, held));
        }
        let Some(k) = (0..running.len()).min_by(|&a, &b| running[a].0.total_cmp(&running[b].0))
        else {
            break;
        };
        let (end, i, held) = running.swap_remove(k);
        now = now.max(end);
        slots.release(held);
        for &r in &readers[i] {
            waiting[r] -= 1;
            if waiting[r] == 0 {
                ready.insert(r);
            }
        }
    }
    now
}
