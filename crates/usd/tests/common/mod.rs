//! What the rendered-pixel tests of the loader share: a temporary directory to write
//! stages (and their textures) into, and an orthographic camera over a 4 x 3 unit
//! view.
#![allow(dead_code)]

use std::path::PathBuf;
use streak_usd::{LoadOptions, Loaded, load};

/// A fresh directory under the system's temporary directory, removed on drop.
pub struct Dir(pub PathBuf);

impl Dir {
    pub fn new(suite: &str, name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("streak-usd-{suite}-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        Self(dir)
    }

    /// Writes `body` after a stage header and [`CAMERA`] into `scene.usda` and loads it.
    pub fn load(&self, body: &str) -> Loaded {
        let file = self.0.join("scene.usda");
        std::fs::write(&file, format!("#usda 1.0\n{CAMERA}\n{body}")).expect("write");
        load(&file, &LoadOptions::default()).unwrap_or_else(|e| panic!("loads: {e}"))
    }
}

/// Writes a `.usdz` package at `path` holding `entries` (name, bytes) in order, stored
/// uncompressed: the first must be the root layer.
pub fn write_package(path: &std::path::Path, entries: &[(&str, &[u8])]) {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).expect("create the package"));
    let stored = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in entries {
        zip.start_file(*name, stored).expect("an entry");
        std::io::Write::write_all(&mut zip, bytes).expect("its bytes");
    }
    zip.finish().expect("the package");
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// An orthographic camera looking down -Z: 4 x 3 units, 8 pixels per unit at
/// 32 x 24.
pub const CAMERA: &str = r#"
def Camera "Cam" {
    token projection = "orthographic"
    float horizontalAperture = 40
    float verticalAperture = 30
    float2 clippingRange = (0.1, 100)
    double3 xformOp:translate = (0, 0, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
"#;
