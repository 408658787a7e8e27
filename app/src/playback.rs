//! Playing a recorded avoidance run (`depthgrid demo --avoid` writes `avoid.csv`): the run, read
//! by the library ([`depthgrid::scene::avoid::Run::from_csv`]), and where the playback stands.

use std::path::Path;
use std::time::Duration;

use depthgrid::scene::avoid::{Run, Tick};

/// A run being played.
pub struct Playback {
    pub run: Run,
    /// Where it came from, as shown.
    pub source: String,
    /// The playback time (seconds of the run).
    pub t: f64,
    pub playing: bool,
    /// Run seconds per wall-clock second.
    pub speed: f64,
    /// The clock reading of the last advance, while playing.
    last: Option<Duration>,
}

impl Playback {
    pub fn new(run: Run, source: String) -> Playback {
        let t = run.ticks.first().map_or(0.0, |tick| tick.t);
        Playback { run, source, t, playing: false, speed: 1.0, last: None }
    }

    /// Reads `path`; the error names the file and line.
    pub fn load(path: &Path) -> Result<Playback, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let run = Run::from_csv(&text, path).map_err(|e| e.to_string())?;
        Ok(Playback::new(run, path.display().to_string()))
    }

    /// The run's first and last tick times (seconds).
    pub fn span(&self) -> (f64, f64) {
        let t = |tick: Option<&Tick>| tick.map_or(0.0, |tick| tick.t);
        (t(self.run.ticks.first()), t(self.run.ticks.last()))
    }

    /// The last tick at or before the playback time (the first when it is earlier).
    pub fn tick(&self) -> &Tick {
        let i = self.run.ticks.partition_point(|tick| tick.t <= self.t);
        &self.run.ticks[i.saturating_sub(1)]
    }

    /// Moves the playback on by the clock time since the last call, while playing; it stops at
    /// the end.
    pub fn advance(&mut self, now: Duration) {
        if !self.playing {
            self.last = None;
            return;
        }
        if let Some(last) = self.last {
            self.t += now.saturating_sub(last).as_secs_f64() * self.speed;
        }
        self.last = Some(now);
        let (start, end) = self.span();
        if self.t >= end {
            self.t = end;
            self.playing = false;
            self.last = None;
        }
        self.t = self.t.max(start);
    }

    /// Plays from the start when at the end, else from where it stands.
    pub fn play(&mut self) {
        let (start, end) = self.span();
        if self.t >= end {
            self.t = start;
        }
        self.playing = true;
        self.last = None;
    }
}
