//! Cross-crate tests live in `tests/`; this library holds their shared fixtures.

use std::path::{Path, PathBuf};

/// The workspace's root directory (the chip images, tools and scripts live there).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("hil-tests sits in the workspace")
        .to_path_buf()
}
