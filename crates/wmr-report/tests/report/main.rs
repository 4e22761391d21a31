//! wmr-report's integration tests, one binary: one module per topic.

mod animation;
mod common;
mod figures;
mod forest;
mod report;
mod study;
mod sweep_report;
