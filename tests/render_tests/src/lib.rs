//! Shared helpers for the end-to-end render tests live in the test files.
