//! A scenario loaded for the runner: its `[runtime]` section (safety limits, watchdogs, the
//! real-time setup) is a scenario section like the others ([`scenario::RuntimeSection`],
//! validated with the rest and settable by `--set runtime.…`).

use scenario::{RuntimeSection, Scenario, ScenarioError, ScenarioFile};

/// A scenario for the runner: the resolved file and the validated scenario.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The scenario file as resolved (`[runtime]` included).
    pub file: ScenarioFile,
    /// The validated scenario.
    pub scenario: Scenario,
}

impl Loaded {
    /// Parses scenario text and applies `--set` overrides (`[runtime]` included), then
    /// validates every section, reporting every problem at once.
    ///
    /// ```
    /// let l = rt::Loaded::from_toml_with("[runtime]\nmax_slew = 3000.0\n", &["runtime.priority=50".into()]).unwrap();
    /// assert_eq!(l.runtime().max_slew, 3000.0);
    /// assert_eq!(l.runtime().priority, 50);
    /// ```
    pub fn from_toml_with(text: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        let file = ScenarioFile::from_toml_with(text, overrides)?;
        let scenario = Scenario::build(&file)?;
        Ok(Self { file, scenario })
    }

    /// The `[runtime]` section.
    pub fn runtime(&self) -> &RuntimeSection {
        self.scenario.runtime()
    }

    /// The scenario's camera pipeline (`camera.pipeline`: geometric, or rendered frames
    /// tracked by the image pipeline).
    pub fn pipeline(&self) -> Result<Box<dyn sim::FramePipeline>, sim::SimError> {
        self.scenario.frame_pipeline()
    }
}
