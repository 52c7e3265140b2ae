//! The CSV result writers: tracks and poses, streamed row by row through an
//! [`AtomicFile`], so a run that fails half-way leaves no truncated result
//! and never clobbers a good file from an earlier run.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::files::AtomicFile;
use crate::model::frame::TrackEstimate;

/// Checks frame order, unique ids and finiteness for any result writer;
/// returns the tracks sorted by id.
pub(crate) fn check_frame<'a>(
    last_frame: &mut Option<i64>,
    frame: i64,
    tracks: &'a [TrackEstimate],
) -> Result<Vec<&'a TrackEstimate>> {
    check_tracks(last_frame, frame, tracks)
}

/// Checks frame order and finiteness shared by both CSV writers.
fn check_tracks<'a>(
    last_frame: &mut Option<i64>,
    frame: i64,
    tracks: &'a [TrackEstimate],
) -> Result<Vec<&'a TrackEstimate>> {
    if let Some(last) = *last_frame {
        if frame <= last {
            return Err(Error::Internal(format!(
                "frame {frame} written after frame {last}: output frames must increase"
            )));
        }
    }
    *last_frame = Some(frame);
    let mut sorted: Vec<&TrackEstimate> = tracks.iter().collect();
    sorted.sort_by_key(|t| t.id);
    for pair in sorted.windows(2) {
        if pair[0].id == pair[1].id {
            return Err(Error::Internal(format!(
                "track id {} appears twice in frame {frame}",
                pair[0].id
            )));
        }
    }
    for t in &sorted {
        let values = t.centre.iter().chain(&t.half);
        let joints = t.keypoints.iter().flatten().flat_map(|(p, _)| p.iter());
        if !values.chain(joints).all(|v| v.is_finite()) {
            return Err(Error::Internal(format!(
                "track {} has a non-finite value in frame {frame}",
                t.id
            )));
        }
    }
    Ok(sorted)
}

/// The columns every tracks CSV has.
pub const TRACK_COLUMNS: [&str; 8] = ["frame", "id", "x", "y", "z", "half_x", "half_y", "half_z"];
/// The optional velocity columns (`[output] velocity`), after those.
pub const VELOCITY_COLUMNS: [&str; 3] = ["vx", "vy", "vz"];
/// The optional centre-std columns (`[output] covariance`), last.
pub const STD_COLUMNS: [&str; 3] = ["std_x", "std_y", "std_z"];

/// Optional columns of the tracks output (CSV and `track stream`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TrackColumns {
    /// The centre's velocity `vx,vy,vz`, m/s.
    pub velocity: bool,
    /// The centre's standard deviations `std_x,std_y,std_z`, m.
    pub covariance: bool,
}

impl TrackColumns {
    /// The header names, in order.
    pub fn header(&self) -> Vec<&'static str> {
        let mut names = TRACK_COLUMNS.to_vec();
        if self.velocity {
            names.extend(VELOCITY_COLUMNS);
        }
        if self.covariance {
            names.extend(STD_COLUMNS);
        }
        names
    }

    /// The columns a header names, if it is a tracks header.
    pub fn from_header(names: &[&str]) -> Option<TrackColumns> {
        [false, true]
            .into_iter()
            .flat_map(|velocity| {
                [false, true].map(|covariance| TrackColumns {
                    velocity,
                    covariance,
                })
            })
            .find(|c| c.header() == names)
    }
}

/// Writes `frame,id,x,y,z,half_x,half_y,half_z` rows (metres, 5 decimals,
/// sorted by id within a frame), plus the [`TrackColumns`] asked for,
/// atomically.
pub struct TrackCsvWriter {
    out: AtomicFile,
    last_frame: Option<i64>,
    columns: TrackColumns,
}

impl TrackCsvWriter {
    /// Creates the (temporary) file and writes the header.
    pub fn create(path: &Path) -> Result<TrackCsvWriter> {
        TrackCsvWriter::create_with(path, TrackColumns::default())
    }

    /// [`TrackCsvWriter::create`] with optional columns.
    pub fn create_with(path: &Path, columns: TrackColumns) -> Result<TrackCsvWriter> {
        let mut out = AtomicFile::create(path)?;
        writeln!(out, "{}", columns.header().join(",")).map_err(|e| Error::io(path, e))?;
        Ok(TrackCsvWriter {
            out,
            last_frame: None,
            columns,
        })
    }

    /// Writes the tracks of one frame; frames must be given in increasing
    /// order and ids must be unique within a frame.
    pub fn write_frame(&mut self, frame: i64, tracks: &[TrackEstimate]) -> Result<()> {
        let sorted = check_tracks(&mut self.last_frame, frame, tracks)?;
        for t in sorted {
            let [x, y, z] = t.centre;
            let [hx, hy, hz] = t.half;
            let mut row = format!(
                "{frame},{},{x:.5},{y:.5},{z:.5},{hx:.5},{hy:.5},{hz:.5}",
                t.id
            );
            let extra = [
                (self.columns.velocity, t.velocity),
                (self.columns.covariance, t.centre_std),
            ];
            if extra
                .iter()
                .any(|(on, v)| *on && !v.iter().all(|x| x.is_finite()))
            {
                return Err(Error::Internal(format!(
                    "track {} has a non-finite velocity or std in frame {frame}",
                    t.id
                )));
            }
            if self.columns.velocity {
                let [vx, vy, vz] = t.velocity;
                row.push_str(&format!(",{vx:.5},{vy:.5},{vz:.5}"));
            }
            if self.columns.covariance {
                let [sx, sy, sz] = t.centre_std;
                row.push_str(&format!(",{sx:.5},{sy:.5},{sz:.5}"));
            }
            writeln!(self.out, "{row}").map_err(|e| Error::io(self.out.path(), e))?;
        }
        Ok(())
    }

    /// Commits the file: until then the target is untouched.
    pub fn finish(self) -> Result<()> {
        self.out.commit()
    }
}

/// Writes `frame,id,joint,x,y,z,observed` rows (joint index in the
/// skeleton's order, metres with 5 decimals, `observed` 1 for a joint
/// triangulated from recent views and 0 otherwise; `x,y,z` empty for a joint
/// no camera measured recently), sorted by id then joint, atomically.
pub struct PoseCsvWriter {
    out: AtomicFile,
    last_frame: Option<i64>,
}

impl PoseCsvWriter {
    /// Creates the (temporary) file and writes the header.
    pub fn create(path: &Path) -> Result<PoseCsvWriter> {
        let mut out = AtomicFile::create(path)?;
        writeln!(out, "frame,id,joint,x,y,z,observed").map_err(|e| Error::io(path, e))?;
        Ok(PoseCsvWriter {
            out,
            last_frame: None,
        })
    }

    /// Writes the joints of every track of one frame (tracks without
    /// keypoints write nothing); frames must be given in increasing order.
    pub fn write_frame(&mut self, frame: i64, tracks: &[TrackEstimate]) -> Result<()> {
        let sorted = check_tracks(&mut self.last_frame, frame, tracks)?;
        for t in sorted {
            for (j, joint) in t.keypoints.iter().enumerate() {
                match joint {
                    Some(([x, y, z], observed)) => writeln!(
                        self.out,
                        "{frame},{},{j},{x:.5},{y:.5},{z:.5},{}",
                        t.id,
                        u8::from(*observed)
                    ),
                    // Not measured recently: the position is unknown.
                    None => writeln!(self.out, "{frame},{},{j},,,,0", t.id),
                }
                .map_err(|e| Error::io(self.out.path(), e))?;
            }
        }
        Ok(())
    }

    /// Commits the file: until then the target is untouched.
    pub fn finish(self) -> Result<()> {
        self.out.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::files::testutil::temp_dir;

    fn track(id: u64, x: f64) -> TrackEstimate {
        TrackEstimate {
            id,
            centre: [x, 2.0, 0.9],
            half: [0.3, 0.3, 0.9],
            keypoints: vec![
                Some(([x, 2.0, 1.7], true)),
                Some(([x, 2.0, 0.1], false)),
                None,
            ],
            ..TrackEstimate::default()
        }
    }

    fn names_in(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn committed_file_appears_with_parents_and_no_temp_is_left() {
        let dir = temp_dir("atomic");
        let path = dir.join("a/b/out.txt");
        let mut f = AtomicFile::create(&path).unwrap();
        f.write_all(b"hello").unwrap();
        assert!(!path.exists());
        f.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "hello");
        assert_eq!(names_in(&dir.join("a/b")), ["out.txt"]);
    }

    #[test]
    fn dropped_file_leaves_the_old_target_alone() {
        let dir = temp_dir("atomic-drop");
        let path = dir.join("out.txt");
        std::fs::write(&path, "good").unwrap();
        {
            let mut f = AtomicFile::create(&path).unwrap();
            f.write_all(b"half-writ").unwrap();
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "good");
        assert_eq!(names_in(&dir), ["out.txt"]);
    }

    #[test]
    fn track_and_pose_rows_are_sorted() {
        let dir = temp_dir("csv");
        let mut w = TrackCsvWriter::create(&dir.join("t.csv")).unwrap();
        w.write_frame(3, &[track(7, 1.0), track(2, 4.0)]).unwrap();
        w.write_frame(4, &[]).unwrap();
        assert!(matches!(w.write_frame(4, &[]), Err(Error::Internal(_))));
        w.finish().unwrap();
        let text = std::fs::read_to_string(dir.join("t.csv")).unwrap();
        assert_eq!(
            text,
            "frame,id,x,y,z,half_x,half_y,half_z\n\
             3,2,4.00000,2.00000,0.90000,0.30000,0.30000,0.90000\n\
             3,7,1.00000,2.00000,0.90000,0.30000,0.30000,0.90000\n"
        );
        let mut w = PoseCsvWriter::create(&dir.join("p.csv")).unwrap();
        w.write_frame(1, &[track(5, 1.0), track(1, 2.0)]).unwrap();
        assert!(matches!(
            w.write_frame(2, &[track(1, 1.0), track(1, 2.0)]),
            Err(Error::Internal(_))
        ));
        w.finish().unwrap();
        let text = std::fs::read_to_string(dir.join("p.csv")).unwrap();
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows[0], "frame,id,joint,x,y,z,observed");
        assert_eq!(rows[1], "1,1,0,2.00000,2.00000,1.70000,1");
        assert_eq!(rows[2], "1,1,1,2.00000,2.00000,0.10000,0");
        assert_eq!(rows[3], "1,1,2,,,,0");
        assert!(rows[4].starts_with("1,5,0,"));
        assert_eq!(rows.len(), 7);
    }
}
