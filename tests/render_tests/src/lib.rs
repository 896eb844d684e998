//! Shared helpers for the end-to-end render tests: most live in the test
//! files; the generated scale scene (`big_scene`) is also written by the
//! `make_big_scene` binary for the figures in docs/assets.md.

pub mod big_scene;
