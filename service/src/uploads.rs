//! tus 1.0 uploads.

use std::path::{Path, PathBuf};

use axum::Router;

use crate::{AppState, ServiceConfig};

#[derive(Debug)]
pub struct Uploads {
    dir: PathBuf,
}

impl Uploads {
    pub fn open(root: &Path, _config: &ServiceConfig) -> std::io::Result<Self> {
        let dir = root.join("uploads");
        std::fs::create_dir_all(&dir)?;
        Ok(Self { dir })
    }

    pub fn writable(&self) -> bool {
        self.dir.is_dir()
    }

    pub fn remove_expired(&self) {}
}

pub fn router() -> Router<AppState> {
    Router::new()
}
