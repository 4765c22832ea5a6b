//! One module per command that renders or measures: its arguments and what
//! it does. The commands that only read or write files (`scenes`,
//! `convert`, `error`, `merge`) stay in `main.rs`.

pub mod compare;
pub mod estimators;
pub mod reference;
pub mod render;
