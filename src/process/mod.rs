//! The processes `pipe` starts: stopped cleanly on a signal ([`interrupt`]), never outliving
//! `pipe`, even when it is killed ([`watchdog`]), and never handed `pipe`'s secrets
//! ([`secrets`]). Below the engine: the scheduler, the stages that run programs and the
//! backends all start processes through it.

pub mod interrupt;
pub mod secrets;
pub mod watchdog;
