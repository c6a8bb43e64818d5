//! The detectors as the subcommands run them: each method of a kind behind one front, with the
//! JSON record of a frame. Shared by the detection subcommands, `alight eval` and `alight bench`.

pub mod horizon;
pub mod runway;
pub mod target;
