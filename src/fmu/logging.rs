//! Log categories, their filter, and the hand-over of messages to the importer's logger.
//!
//! The instance formats every message itself and hands it to a [`Sink`], which the FMI layer
//! builds from the importer's callback (src/fmi2/: as the argument of a `"%s"` format, so no
//! text of ours is ever read as a format string). Messages of `logStatusError` are always
//! delivered (an error the environment cannot see is of no use); the other categories follow
//! `loggingOn` of instantiation and the debug-logging call.

use super::variables::LOG_CATEGORIES;

/// A log category of the modelDescription's LogCategories.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// Errors: rejected calls and values, failed steps.
    Error,
    /// Warnings.
    Warning,
    /// Integrator work and initialisation details.
    Solver,
    /// Every FMI call.
    All,
    /// `model = auto`: the switches of rungs with their reasons.
    ModelSwitch,
}

impl Category {
    pub const ALL: [Category; 5] = [Category::Error, Category::Warning, Category::Solver, Category::All, Category::ModelSwitch];

    /// The category's name in the modelDescription.
    pub fn name(self) -> &'static str {
        match self {
            Category::Error => "logStatusError",
            Category::Warning => "logStatusWarning",
            Category::Solver => "logSolver",
            Category::All => "logAll",
            Category::ModelSwitch => "logModelSwitch",
        }
    }

    fn bit(self) -> u8 {
        1 << (self as u8)
    }

    /// The category of a name, if declared.
    pub fn from_name(name: &str) -> Option<Category> {
        Category::ALL.into_iter().find(|c| c.name() == name)
    }
}

const _: () = {
    // The categories above are exactly the ones build.rs found in the XML, in order.
    assert!(LOG_CATEGORIES.len() == Category::ALL.len());
};

/// The status a message is logged with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Ok,
    Warning,
    Discard,
    Error,
}

/// Where delivered messages go: (status level, category name, message).
pub type Sink = Box<dyn Fn(Level, &str, &str) + Send>;

/// The importer's logger plus the filter of categories.
pub struct Logger {
    sink: Option<Sink>,
    instance_name: String,
    enabled: u8,
    logging_on_at_instantiate: bool,
}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger").field("instance_name", &self.instance_name).field("enabled", &self.enabled).finish()
    }
}

impl Logger {
    /// A logger for an instance; `sink` may be None (messages are dropped).
    pub fn new(sink: Option<Sink>, instance_name: &str, logging_on: bool) -> Logger {
        let mut l = Logger { sink, instance_name: instance_name.to_string(), enabled: 0, logging_on_at_instantiate: logging_on };
        l.reset();
        l
    }

    /// A logger that drops every message (for instances driven from Rust).
    pub fn silent(instance_name: &str) -> Logger {
        Logger::new(None, instance_name, false)
    }

    /// Back to the filter of fmi2Instantiate: every category if loggingOn was true, else
    /// errors and warnings only.
    pub fn reset(&mut self) {
        self.enabled = if self.logging_on_at_instantiate {
            Category::ALL.iter().fold(0, |m, c| m | c.bit())
        } else {
            Category::Error.bit() | Category::Warning.bit()
        };
    }

    /// The instance name given to fmi2Instantiate.
    pub fn instance_name(&self) -> &str {
        &self.instance_name
    }

    /// fmi2SetDebugLogging: `categories` empty means all of them. Returns the unknown names.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Vec<String> {
        let mut unknown = Vec::new();
        let selected: Vec<Category> = if categories.is_empty() {
            Category::ALL.to_vec()
        } else {
            categories
                .iter()
                .filter_map(|n| {
                    let c = Category::from_name(n);
                    if c.is_none() {
                        unknown.push((*n).to_string());
                    }
                    c
                })
                .collect()
        };
        for c in selected {
            if on {
                self.enabled |= c.bit();
            } else {
                self.enabled &= !c.bit();
            }
        }
        unknown
    }

    /// Whether a message of this category would be delivered (check before formatting).
    #[inline]
    pub fn enabled(&self, category: Category) -> bool {
        self.sink.is_some() && (category == Category::Error || self.enabled & category.bit() != 0)
    }

    /// Deliver a message.
    pub fn log(&self, level: Level, category: Category, message: &str) {
        if !self.enabled(category) {
            return;
        }
        if let Some(sink) = &self.sink {
            sink(level, category.name(), message);
        }
    }
}
