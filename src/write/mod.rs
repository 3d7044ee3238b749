//! Writers: atomic files and directories, Parquet, session directories. They take what they
//! write as arguments and read nothing back (the work-dir files' readers are in `work/`).

pub mod atomic;
pub mod parquet;
pub mod session;
