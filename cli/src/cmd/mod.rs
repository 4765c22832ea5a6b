//! One module per command that renders or measures (its arguments and
//! what it does), and one for the commands that only read or write files.

pub mod compare;
pub mod estimators;
pub mod files;
pub mod reference;
pub mod render;
