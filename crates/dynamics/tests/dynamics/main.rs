//! slung-dynamics' integration tests: one test binary, each file a module (one link, not four).

mod cable;
mod physics;
mod release;
mod team;
