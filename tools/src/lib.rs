//! What the workspace's programs share — the `leverarm` command line (`cli/`) and the paper
//! reproduction (`paper/`): their errors' common part and the one-line report ([`Error`],
//! [`report`]), the layout of their JSON ([`json`]), numbers as text ([`Num`]), the
//! removal of temporary files and directories on an interrupt ([`interrupt`]) and the shards
//! and partial results of a run split across processes ([`shard`]). It depends on
//! nothing of either program; the `leverarm` library does not depend on it.

mod error;
pub mod interrupt;
pub mod json;
mod num;
pub mod report;
pub mod shard;

pub use error::Error;
pub use num::Num;
