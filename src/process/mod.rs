//! The processes `pipe` starts: stopped cleanly on a signal ([`interrupt`]) and never
//! outliving `pipe`, even when it is killed ([`watchdog`]). Below the engine: the scheduler,
//! the stages that run programs and the backends all start processes through it.

pub mod interrupt;
pub mod watchdog;
