//! What the workspace's programs share — the `leverarm` command line (`cli/`), the paper
//! reproduction (`paper/`) and the MIMU4444 runs (`mimu4444/`): their errors' common part and
//! the one-line report ([`Error`], [`report`]), the layout of their JSON ([`json`]), numbers
//! as text ([`Num`]), the removal of temporary files and directories on an interrupt
//! ([`interrupt`]), output directories written whole or not at all ([`staging`]), the
//! shards and partial results of a run split across processes ([`shard`]) and, with the
//! feature `plot`, SVG figures (`plot`). It depends on none of the programs; the
//! `leverarm` library does not depend on it.

mod error;
pub mod interrupt;
pub mod json;
mod num;
#[cfg(feature = "plot")]
pub mod plot;
pub mod report;
pub mod shard;
pub mod staging;
pub mod text;

pub use error::Error;
pub use num::Num;
