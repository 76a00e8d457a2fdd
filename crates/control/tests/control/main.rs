//! slung-control's integration tests: one test binary, each file a module (one link, not four).

mod closed_loop;
mod linearisation;
mod team;
mod team_pfl;
