//! Files in and out: whole text files read with the right error class,
//! JSON errors turned into input errors at their line, and [`AtomicFile`],
//! an output that appears whole or not at all (written to a hidden
//! temporary file beside the target and renamed over it on
//! [`AtomicFile::commit`]). Everything in `io` reads and writes through here.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Distinguishes temporary files of one process writing the same target.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file written under a temporary name and renamed into place on commit.
///
/// Dropping it without [`AtomicFile::commit`] removes the temporary file and
/// leaves any existing target untouched.
pub struct AtomicFile {
    target: PathBuf,
    temp: PathBuf,
    /// `None` once committed.
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Creates the parent folders and the temporary file
    /// `.<name>.tmp-<pid>-<n>` beside `path`.
    pub fn create(path: &Path) -> Result<AtomicFile> {
        let Some(name) = path.file_name() else {
            return Err(Error::input(path, None, "output path does not name a file"));
        };
        let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
        if let Some(dir) = parent {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp_name = format!(".{}.tmp-{}-{n}", name.to_string_lossy(), std::process::id());
        let temp = match parent {
            Some(dir) => dir.join(temp_name),
            None => PathBuf::from(temp_name),
        };
        let file = File::create(&temp).map_err(|e| Error::io(&temp, e))?;
        Ok(AtomicFile {
            target: path.to_path_buf(),
            temp,
            out: Some(BufWriter::new(file)),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// Flushes, syncs to disk and renames the temporary file over the target.
    pub fn commit(mut self) -> Result<()> {
        let Some(out) = self.out.take() else {
            return Err(Error::Internal("AtomicFile committed twice".into()));
        };
        let file = out
            .into_inner()
            .map_err(|e| Error::io(&self.temp, e.into_error()))?;
        // Without the sync a crash after the rename could leave an empty file
        // under the target name on some file systems.
        file.sync_all().map_err(|e| Error::io(&self.temp, e))?;
        drop(file);
        std::fs::rename(&self.temp, &self.target).map_err(|e| Error::io(&self.target, e))?;
        // Make the rename itself durable; not every platform can open a
        // folder for syncing, and the data is already safe, so this is best
        // effort.
        if let Some(dir) = self.target.parent().filter(|p| !p.as_os_str().is_empty()) {
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }

    /// The open writer, or an error once committed (cannot happen through
    /// the public API, which consumes `self` on commit).
    fn writer(&mut self) -> std::io::Result<&mut BufWriter<File>> {
        self.out
            .as_mut()
            .ok_or_else(|| std::io::Error::other("write after commit"))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer()?.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.writer()?.write_all(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer()?.flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(out) = self.out.take() {
            // Not committed: throw the partial output away. Errors are
            // ignored because there is nobody left to report them to.
            drop(out);
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// A fresh number for a temporary name (unique within the process).
pub(crate) fn next_temp_number() -> u64 {
    TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
}

/// Reads a whole text file; missing files are I/O errors, bad UTF-8 is input.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        Error::input(
            path,
            None,
            format!(
                "not UTF-8 text (bad byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Turns a serde_json error into an input error at its line, prefixed with
/// `context` (what was being read) so the user knows which field is wrong.
pub(crate) fn json_error(path: &Path, context: &str, e: &serde_json::Error) -> Error {
    let line = (e.line() > 0).then_some(e.line());
    Error::input(path, line, json_message(context, e))
}

/// The message of a serde_json error without its " at line L column C"
/// suffix (the line goes into the error's own slot), keeping the column.
pub(crate) fn json_message(context: &str, e: &serde_json::Error) -> String {
    let text = e.to_string();
    let text = match text.rfind(" at line ") {
        Some(i) => &text[..i],
        None => text.as_str(),
    };
    if context.is_empty() {
        format!("{text} (column {})", e.column())
    } else {
        format!("{context}: {text} (column {})", e.column())
    }
}

/// The path an error about a list of input paths is reported against: the
/// first one, or `-` (standard input) when the list is empty.
pub(crate) fn first_path(paths: &[PathBuf]) -> &Path {
    paths.first().map_or(Path::new("-"), PathBuf::as_path)
}

/// Helpers shared by the unit tests of the readers.
#[cfg(test)]
pub(crate) mod testutil {
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicUsize, Ordering};

    static COUNTER: AtomicUsize = AtomicUsize::new(0);

    /// A fresh empty folder under the system temp folder.
    pub fn temp_dir(tag: &str) -> PathBuf {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("track-io-unit-{}-{tag}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Writes `text` to `name` in a fresh temp folder and returns its path.
    pub fn temp_file(name: &str, text: &str) -> PathBuf {
        let path = temp_dir(name).join(name);
        std::fs::write(&path, text).unwrap();
        path
    }
}
