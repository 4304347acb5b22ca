//! Profiles of the console: calibrated hand mappings in one folder, one
//! JSON file each (what `phalanx map --mapping` reads), written so that a
//! crash leaves the old file whole.

use crate::error::{Result, refused};
use crate::message::check_name;
use phalanx_glove::HandMapping;
use phalanx_math::Persist;
use std::path::{Path, PathBuf};

/// The most profiles listed.
pub const MAX_PROFILES: usize = 1000;

/// A folder of profiles.
#[derive(Debug, Clone)]
pub struct ProfileStore {
    folder: PathBuf,
}

impl ProfileStore {
    /// The store in `folder`, made if missing.
    ///
    /// # Errors
    ///
    /// A folder that cannot be made.
    pub fn open(folder: impl Into<PathBuf>) -> Result<Self> {
        let folder = folder.into();
        std::fs::create_dir_all(&folder)
            .map_err(|e| refused(format!("profile folder {}: {e}", folder.display())))?;
        Ok(Self { folder })
    }

    /// The folder.
    pub fn folder(&self) -> &Path {
        &self.folder
    }

    /// The file of profile `name`.
    ///
    /// # Errors
    ///
    /// A name that is not a plain file name ([`check_name`]).
    pub fn path(&self, name: &str) -> Result<PathBuf> {
        check_name(name)?;
        Ok(self.folder.join(format!("{name}.json")))
    }

    /// Saves `mapping` as profile `name` (written to a temporary file,
    /// synced, then renamed over the old one); returns its path.
    ///
    /// # Errors
    ///
    /// A bad name or a failed write (the old profile stays then). Errors
    /// name the profile, not the server's folder: a page sees them.
    pub fn save(&self, name: &str, mapping: &HandMapping) -> Result<PathBuf> {
        let path = self.path(name)?;
        mapping.save(&path).map_err(|e| {
            refused(format!(
                "profile {name:?} could not be saved ({})",
                without_folder(&e, &self.folder)
            ))
        })?;
        Ok(path)
    }

    /// Loads profile `name`.
    ///
    /// # Errors
    ///
    /// A bad name, a missing or unreadable file, a mapping that fails its
    /// checks; named by the profile, as [`ProfileStore::save`]'s.
    pub fn load(&self, name: &str) -> Result<HandMapping> {
        let path = self.path(name)?;
        let file = std::fs::File::open(&path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => refused(format!("no profile {name:?}")),
            kind => refused(format!("profile {name:?} could not be read ({kind})")),
        })?;
        HandMapping::from_reader(std::io::BufReader::new(file)).map_err(|e| {
            refused(format!(
                "profile {name:?} is not a hand mapping ({})",
                without_folder(&e, &self.folder)
            ))
        })
    }

    /// The profiles' names, sorted, [`MAX_PROFILES`] at most.
    pub fn list(&self) -> Vec<String> {
        let Ok(entries) = std::fs::read_dir(&self.folder) else {
            return Vec::new();
        };
        let mut names: Vec<String> = entries
            .take(10 * MAX_PROFILES)
            .filter_map(|e| {
                let name = e.ok()?.file_name().into_string().ok()?;
                let stem = name.strip_suffix(".json")?;
                check_name(stem).ok()?;
                Some(stem.to_string())
            })
            .take(MAX_PROFILES)
            .collect();
        names.sort();
        names
    }
}

/// An error's text with the profile folder's path taken out (the file
/// names in it stay: they are the profiles' own, and the temporary file's).
fn without_folder(e: &impl std::fmt::Display, folder: &Path) -> String {
    let shown = folder.display().to_string();
    e.to_string()
        .replace(&format!("{shown}/"), "")
        .replace(&shown, "the profile folder")
}
