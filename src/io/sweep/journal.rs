//! The sweep journal: an append-only file, one line per finished point, that makes a sweep
//! resumable after SIGINT, SIGTERM, SIGKILL or power loss.
//!
//! Each line is `CRC32 JSON\n` (8 hex digits of the CRC-32 of the JSON text, a space, the JSON);
//! the first line is the header (the spec, its hash, the options that shape the results), each
//! further line a [`PointResult`]. A line is only appended, never rewritten, so only the last one
//! can be torn by a crash; reading stops at the first line that is incomplete or fails its CRC,
//! and everything from there on is redone.

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::io::sweep::record::PointResult;

/// Version of the journal format.
pub const FORMAT: u32 = 1;

/// How often appended records are synced to disk (and at the end).
const SYNC_EVERY: Duration = Duration::from_secs(1);

/// Largest journal read (100 000 points take ~60 MB).
const MAX_JOURNAL_BYTES: u64 = 4 << 30;

/// What a sweep directory holds: the spec and every option that shapes the results. Written
/// once, as `DIR/manifest.json`, by the first run into the directory; every later run (another
/// shard, `--resume`, `--merge`) must match it, so one directory never mixes two sweeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub plan_sweep_manifest: u32,
    pub spec: serde_json::Value,
    pub spec_hash: String,
    /// The base config file, its path resolved (absolute, symbolic links and `..` resolved): a
    /// resumed run names the same file however its `config =` spells it.
    pub base_config: String,
    pub points: usize,
    /// N of `--shard I/N` (or of the Slurm array); absent for a sweep run whole.
    pub shards: Option<usize>,
    pub warm_start: String,
    /// `--warm-start-check K`: every warm-started point the check picks (about one in K) is also
    /// solved cold; 0 without warm starts or checks. Absent in manifests of older sweeps (0).
    #[serde(default)]
    pub warm_start_check: usize,
    pub trajectories: bool,
    /// `--max-seconds`, the time budget of each point.
    pub max_seconds: Option<f64>,
}

/// The manifest's file name in DIR.
pub const MANIFEST: &str = "manifest.json";

#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: io::Error },
    #[error("{path} is not a plan sweep manifest ({message}); choose another --out-dir")]
    Invalid { path: PathBuf, message: String },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: io::Error },
}

impl Manifest {
    /// The manifest in `dir`, if there is one.
    pub fn read(dir: &Path) -> Result<Option<Manifest>, ManifestError> {
        let path = dir.join(MANIFEST);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(ManifestError::Read { path, source }),
        };
        serde_json::from_str(&text).map(Some).map_err(|e| ManifestError::Invalid { path, message: e.to_string() })
    }

    /// Writes the manifest into `dir` unless one is there already, which is then returned
    /// (another shard may have written it first). A signal waits until it is done.
    pub fn create(&self, dir: &Path) -> Result<Option<Manifest>, ManifestError> {
        crate::io::output::whole(|| self.create_now(dir))
    }

    fn create_now(&self, dir: &Path) -> Result<Option<Manifest>, ManifestError> {
        let path = dir.join(MANIFEST);
        let write = |source| ManifestError::Write { path: path.clone(), source };
        // Written whole to a temporary file, then linked to its name (link(2) never replaces):
        // another shard starting at the same instant sees no manifest or a complete one.
        use std::os::unix::fs::PermissionsExt;
        let mut temp = tempfile::Builder::new()
            .prefix(".manifest.json.")
            .suffix(".tmp")
            .permissions(std::fs::Permissions::from_mode(0o666))
            .tempfile_in(dir)
            .map_err(write)?;
        let mut text = serde_json::to_string_pretty(self).map_err(|e| write(io::Error::other(e)))?;
        text.push('\n');
        temp.write_all(text.as_bytes()).and_then(|()| temp.as_file().sync_all()).map_err(write)?;
        match std::fs::hard_link(temp.path(), &path) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => return Manifest::read(dir),
            Err(e) => return Err(write(e)),
        }
        crate::io::output::sync_directory(dir).map_err(write)?;
        Ok(None)
    }

    /// How `now` differs from this manifest (empty: the same sweep); the CLI words each in terms
    /// of its flags.
    pub fn differences(&self, now: &Manifest) -> Vec<Difference> {
        let mut out: Vec<Difference> =
            crate::io::sweep::spec::differences(&self.spec, &now.spec).into_iter().map(Difference::Spec).collect();
        if self.base_config != now.base_config {
            out.push(Difference::ConfigPath { was: self.base_config.clone(), now: now.base_config.clone() });
        }
        if out.is_empty() && self.spec_hash != now.spec_hash {
            out.push(Difference::BaseConfig(now.spec["config"].as_str().unwrap_or("the base config").to_string()));
        }
        if self.warm_start != now.warm_start {
            out.push(Difference::WarmStart { was: self.warm_start.clone(), now: now.warm_start.clone() });
        }
        if self.warm_start_check != now.warm_start_check {
            out.push(Difference::WarmStartCheck { was: self.warm_start_check, now: now.warm_start_check });
        }
        if self.trajectories != now.trajectories {
            out.push(Difference::Trajectories { was: self.trajectories, now: now.trajectories });
        }
        if self.max_seconds != now.max_seconds {
            out.push(Difference::MaxSeconds { was: self.max_seconds, now: now.max_seconds });
        }
        if self.shards != now.shards {
            out.push(Difference::Shards { was: self.shards, now: now.shards });
        }
        out
    }
}

/// One way a run differs from the sweep a directory holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Difference {
    /// A difference of the spec, worded by `spec::differences`.
    Spec(String),
    /// The base config (named as the spec names it) says something else now.
    BaseConfig(String),
    /// `config =` names another file now (resolved paths).
    ConfigPath {
        was: String,
        now: String,
    },
    WarmStart {
        was: String,
        now: String,
    },
    /// `--warm-start-check K` (0: none).
    WarmStartCheck {
        was: usize,
        now: usize,
    },
    /// Whether trajectories are written.
    Trajectories {
        was: bool,
        now: bool,
    },
    /// The time budget per point.
    MaxSeconds {
        was: Option<f64>,
        now: Option<f64>,
    },
    /// The number of shards (`None`: run whole).
    Shards {
        was: Option<usize>,
        now: Option<usize>,
    },
}

/// What a journal was started for: a resumed run must match it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub plan_sweep_journal: u32,
    pub manifest: Manifest,
    /// `[I, N]` of `--shard I/N`, or absent for the whole sweep.
    pub shard: Option<[usize; 2]>,
}

#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error("cannot read the sweep journal {path}: {source}")]
    Read { path: PathBuf, source: io::Error },
    #[error(
        "{path} is not a plan sweep journal (its first line is not a valid header); \
         choose another --out-dir, or remove the directory to start over"
    )]
    NotAJournal { path: PathBuf },
}

/// A journal read back: its header, the records before the first damaged line, and where that
/// line starts.
#[derive(Debug)]
pub struct Recovered {
    pub header: Header,
    pub records: Vec<PointResult>,
    /// Byte length of the valid part (the header and `records`).
    pub valid_bytes: u64,
    /// The first line dropped and how many lines it and those after it were, when any was.
    pub dropped: Option<(usize, usize)>,
}

/// An open journal, appended to.
#[derive(Debug)]
pub struct Journal {
    file: File,
    path: PathBuf,
    last_sync: Instant,
    dirty: bool,
}

fn line(json: &str) -> String {
    format!("{:08x} {json}\n", crc32fast::hash(json.as_bytes()))
}

/// The JSON of a line whose CRC matches.
fn checked(text: &str) -> Option<&str> {
    let (crc, json) = text.split_once(' ')?;
    (crc.len() == 8 && u32::from_str_radix(crc, 16).ok()? == crc32fast::hash(json.as_bytes())).then_some(json)
}

impl Journal {
    /// Starts a new journal (the file must not exist) and syncs its header to disk; a signal
    /// waits until it is done, so a journal never lacks its header.
    pub fn create(path: &Path, header: &Header) -> io::Result<Journal> {
        crate::io::output::whole(|| Journal::create_now(path, header))
    }

    fn create_now(path: &Path, header: &Header) -> io::Result<Journal> {
        let mut file = OpenOptions::new().append(true).create_new(true).open(path)?;
        let json = serde_json::to_string(header).map_err(io::Error::other)?;
        file.write_all(line(&json).as_bytes())?;
        file.sync_all()?;
        if let Some(dir) = path.parent() {
            crate::io::output::sync_directory(dir)?;
        }
        Ok(Journal { file, path: path.to_path_buf(), last_sync: Instant::now(), dirty: false })
    }

    /// Reads a journal back, stopping at the first incomplete or damaged line.
    pub fn read(path: &Path) -> Result<Recovered, JournalError> {
        let read_err = |source| JournalError::Read { path: path.to_path_buf(), source };
        let bytes = crate::io::output::read_bounded(path, MAX_JOURNAL_BYTES)
            .map_err(read_err)?
            .ok_or_else(|| read_err(io::Error::other("larger than 4 GiB")))?;
        let mut lines = bytes.split_inclusive(|&b| b == b'\n');
        let not_a_journal = || JournalError::NotAJournal { path: path.to_path_buf() };
        let first = lines.next().ok_or_else(not_a_journal)?;
        let header: Header = std::str::from_utf8(first)
            .ok()
            .and_then(|t| t.strip_suffix('\n'))
            .and_then(checked)
            .and_then(|json| serde_json::from_str(json).ok())
            .filter(|h: &Header| h.plan_sweep_journal == FORMAT)
            .ok_or_else(not_a_journal)?;
        let mut valid_bytes = first.len() as u64;
        let mut records = Vec::new();
        let mut dropped = None;
        let rest: Vec<&[u8]> = lines.collect();
        for (i, raw) in rest.iter().enumerate() {
            let record = std::str::from_utf8(raw)
                .ok()
                .and_then(|t| t.strip_suffix('\n'))
                .and_then(checked)
                .and_then(|json| serde_json::from_str::<PointResult>(json).ok());
            match record {
                Some(r) => {
                    valid_bytes += raw.len() as u64;
                    records.push(r);
                }
                None => {
                    dropped = Some((i + 2, rest.len() - i));
                    break;
                }
            }
        }
        Ok(Recovered { header, records, valid_bytes, dropped })
    }

    /// Reopens a journal for appending after its valid part, cutting off a torn or damaged tail.
    pub fn reopen(path: &Path, valid_bytes: u64) -> io::Result<Journal> {
        let file = OpenOptions::new().write(true).open(path)?;
        if file.metadata()?.len() != valid_bytes {
            crate::io::output::whole(|| file.set_len(valid_bytes).and_then(|()| file.sync_all()))?;
        }
        drop(file);
        let file = OpenOptions::new().append(true).open(path)?;
        Ok(Journal { file, path: path.to_path_buf(), last_sync: Instant::now(), dirty: false })
    }

    /// Appends one record; synced to disk at most a second later (or by [`Journal::sync`]). A
    /// signal waits until the line is written whole.
    pub fn append(&mut self, record: &PointResult) -> io::Result<()> {
        let json = serde_json::to_string(record).map_err(io::Error::other)?;
        crate::io::output::whole(|| self.file.write_all(line(&json).as_bytes()))?;
        self.dirty = true;
        if self.last_sync.elapsed() >= SYNC_EVERY {
            self.sync()?;
        }
        Ok(())
    }

    /// Syncs appended records when the last sync is a second old.
    pub fn sync_if_due(&mut self) -> io::Result<()> {
        if self.dirty && self.last_sync.elapsed() >= SYNC_EVERY { self.sync() } else { Ok(()) }
    }

    /// Syncs every appended record to disk.
    pub fn sync(&mut self) -> io::Result<()> {
        if self.dirty {
            self.file.sync_data()?;
            self.dirty = false;
        }
        self.last_sync = Instant::now();
        Ok(())
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::sweep::record::status;

    fn manifest() -> Manifest {
        Manifest {
            plan_sweep_manifest: FORMAT,
            spec: serde_json::json!({"config": "c.toml"}),
            spec_hash: "00ff".into(),
            base_config: "/d/c.toml".into(),
            points: 3,
            shards: None,
            warm_start: "none".into(),
            warm_start_check: 0,
            trajectories: true,
            max_seconds: None,
        }
    }

    fn header() -> Header {
        Header { plan_sweep_journal: FORMAT, manifest: manifest(), shard: None }
    }

    #[test]
    fn the_first_manifest_wins_and_differences_are_named() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(Manifest::read(dir.path()).unwrap(), None);
        assert_eq!(manifest().create(dir.path()).unwrap(), None);
        let other = Manifest { shards: Some(4), max_seconds: Some(0.5), ..manifest() };
        assert_eq!(other.create(dir.path()).unwrap(), Some(manifest()));
        assert_eq!(
            manifest().differences(&other),
            [Difference::MaxSeconds { was: None, now: Some(0.5) }, Difference::Shards { was: None, now: Some(4) }]
        );
        let changed = Manifest { spec_hash: "11".into(), ..manifest() };
        assert_eq!(manifest().differences(&changed), [Difference::BaseConfig("c.toml".into())]);
        let moved = Manifest { base_config: "/e/c.toml".into(), ..manifest() };
        assert_eq!(
            manifest().differences(&moved),
            [Difference::ConfigPath { was: "/d/c.toml".into(), now: "/e/c.toml".into() }]
        );
    }

    fn record(point: usize) -> PointResult {
        PointResult::failed(point, vec![], status::ERROR, "x".into(), "h".into())
    }

    #[test]
    fn a_torn_or_damaged_tail_is_dropped_and_cut_off_on_reopen() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("journal");
        let mut j = Journal::create(&path, &header()).unwrap();
        j.append(&record(0)).unwrap();
        j.append(&record(2)).unwrap();
        j.sync().unwrap();
        drop(j);
        let full = std::fs::read(&path).unwrap();
        let r = Journal::read(&path).unwrap();
        assert_eq!((r.header, r.records.len(), r.dropped), (header(), 2, None));
        // A torn last line (no newline), then one whose CRC fails.
        for cut in [full.len() - 1, full.len() - 20] {
            std::fs::write(&path, &full[..cut]).unwrap();
            let r = Journal::read(&path).unwrap();
            assert_eq!((r.records.len(), r.dropped), (1, Some((3, 1))));
        }
        let mut flipped = full.clone();
        let at = full.len() - 10;
        flipped[at] ^= 1;
        std::fs::write(&path, &flipped).unwrap();
        let r = Journal::read(&path).unwrap();
        assert_eq!(r.records.iter().map(|r| r.point).collect::<Vec<_>>(), [0]);
        let mut j = Journal::reopen(&path, r.valid_bytes).unwrap();
        j.append(&record(1)).unwrap();
        j.sync().unwrap();
        let r = Journal::read(&path).unwrap();
        assert_eq!(r.records.iter().map(|r| r.point).collect::<Vec<_>>(), [0, 1]);
        assert_eq!(r.dropped, None);
        std::fs::write(&path, b"hello\n").unwrap();
        assert!(matches!(Journal::read(&path), Err(JournalError::NotAJournal { .. })));
    }
}
