//! Video: ffmpeg-next decoding and frame sampling onto the label grid.

pub mod decode;
pub mod motion;
pub mod picture;
pub mod remux;
pub mod sample;

pub use decode::{sample_video, set_ffmpeg_logging, Fit, SampleOptions, VideoReport};
