//! Atomic writes for the io writers: the project's one implementation lives in
//! `crate::report` (temporary name in the destination folder, then rename).
pub use crate::report::temp_path;
pub(crate) use crate::report::write_atomic as write_bytes;
