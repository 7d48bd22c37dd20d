//! The small JSON files stages leave beside their data (what was made and how) and read
//! back from their inputs.

use std::path::Path;

use anyhow::Context as _;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A stage output that is one JSON file: its name defined once, read and written through it.
pub trait JsonArtifact: Serialize + DeserializeOwned {
    /// The file's name in its stage's output folder.
    const FILE: &'static str;

    /// Reads it from an upstream result's folder.
    fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join(Self::FILE);
        let bytes =
            std::fs::read(&path).with_context(|| format!("failed to read {}", path.display()))?;
        serde_json::from_slice(&bytes)
            .with_context(|| format!("{} is not a valid {}", path.display(), Self::FILE))
    }

    /// Writes it into an output folder.
    fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(Self::FILE);
        std::fs::write(&path, self.encode()?)
            .with_context(|| format!("failed to write {}", path.display()))
    }

    /// Its bytes: pretty JSON unless the artifact says otherwise.
    fn encode(&self) -> anyhow::Result<Vec<u8>> {
        serde_json::to_vec_pretty(self).with_context(|| format!("failed to encode {}", Self::FILE))
    }
}
