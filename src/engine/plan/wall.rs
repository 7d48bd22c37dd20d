//! The wall time a plan would take at `--jobs N`: the local scheduler's own policy (the
//! first ready instance in its queue's order — the longest chains first — whose thread
//! slots and GPU are free) played out on the estimated durations, so dependencies and slot
//! limits count, not just the sum of stage times. Cached instances take no time; an
//! instance without an estimate counts as none (the plan says how many have none).

use crate::engine::pipeline::Pipeline;
use crate::engine::plan::{Plan, PlanStatus};
use crate::engine::ready::ReadyQueue;

/// Simulated seconds from start to the last instance's end, running `plan` with `jobs` slots.
pub fn wall_estimate(pipeline: &Pipeline, plan: &Plan, jobs: usize) -> f64 {
    let jobs = jobs.max(1);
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
    // (end time, instance, slots, gpu) of what runs.
    let mut running: Vec<(f64, usize, usize, bool)> = Vec::new();
    let (mut now, mut free, mut gpu_free) = (0.0f64, jobs, true);
    loop {
        let mut started = true;
        // Every instance takes a slot: with none free, nothing starts (and the ready set,
        // which may hold a whole sweep, is not scanned).
        while started && free > 0 {
            started = false;
            let fits = |i: usize| {
                let r = pipeline.instances[i].resources;
                r.threads.clamp(1, jobs) <= free && (!r.gpu || gpu_free)
            };
            let mut pick = ready.next_after(None);
            while let Some(i) = pick.filter(|&i| !fits(i)) {
                pick = ready.next_after(Some(i));
            }
            if let Some(i) = pick {
                ready.remove(i);
                let r = pipeline.instances[i].resources;
                let need = r.threads.clamp(1, jobs);
                free -= need;
                gpu_free &= !r.gpu;
                running.push((now + cost[i], i, need, r.gpu));
                started = true;
            }
        }
        let Some(k) = (0..running.len()).min_by(|&a, &b| running[a].0.total_cmp(&running[b].0))
        else {
            break;
        };
        let (end, i, need, gpu) = running.swap_remove(k);
        now = now.max(end);
        free += need;
        gpu_free |= gpu;
        for &r in &readers[i] {
            waiting[r] -= 1;
            if waiting[r] == 0 {
                ready.insert(r);
            }
        }
    }
    now
}
