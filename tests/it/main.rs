//! The integration tests: one binary (one link against libtorch), one module per concern.
#![allow(
    clippy::too_many_lines,
    reason = "a scenario test reads top to bottom, one step after another"
)]

mod architecture; // which modules may name which
mod caching; // reruns: cached, param edits, renames, early cutoff, --jobs
mod cli; // commands, exit codes, plan/why/show/dag/stages/cache
mod daa_data; // the DAA world and data sets
mod daa_detector; // a small detector in an easy world: recall > 0.2, its detections save encounters in the loop
mod daa_quick; // pipelines/daa-quick.yaml end to end, reruns after edits
mod daa_references; // the closed loop's reference perceptions against the spec
mod deps; // `deps:` files in keys: edits, folders, refusals, undeclared reads, clones
mod engine_properties; // random DAGs, --jobs, renames, matrices on toy stages and a memory store
mod experiments; // --set runs apart from the file's own; journals that survive a move
mod fingerprints; // snapshot of the committed pipelines' keys
mod fuzz; // generated, mutated and raw pipeline files: never a panic or a hang
mod integrity; // private inputs, immutable blobs, odd entries, paths, keys, signals
mod invalid_pipelines; // one fixture per mistake → message with file:line:column
mod kind_versions; // every kind run once: output bytes held against VERSION
mod matrix; // sweeps: expansion, fan-out, gathering, adding values
mod nesting; // instances never run inside one another
mod own_system; // an MDP from numpy files, risk for Python, pipelines/taxi-quick.yaml end to end
mod pendulum; // pipelines/pendulum-quick.yaml end to end, pipe report
mod remote; // shared caches, one file per kind of remote (dir, http, s3): team, poison, killed pushes, gc
mod reproducibility; // the AVX2 pin beside a wider MKL and the baseline; threads in keys; verify --recompute
mod risk; // the distributional DP against Monte Carlo
mod risk_tables; // pipelines/risk-tables.yaml end to end
mod robustness; // SIGKILL, concurrent runs, corrupt blobs
mod slurm; // --executor slurm on a real single-node Slurm: reports, failures, detach, kills
mod slurm_scale; // job arrays, aftercorr chains, max_queued, refused submissions
mod soak; // random kills and concurrent runs against clean runs
mod support;
mod worker_build; // the libtorch worker built on first need ($PIPE_WORKER_BUILD)
