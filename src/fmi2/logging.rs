//! Log categories and the call of the environment's logger.
//!
//! The FMU formats every message itself and hands it to the (variadic C) logger as the argument
//! of a `"%s"` format, so no text of ours is ever read as a format string. Messages of
//! `logStatusError` are always delivered (an error the environment cannot see is of no use);
//! the other categories follow `loggingOn` of fmi2Instantiate and fmi2SetDebugLogging.

use std::ffi::{c_char, CString};

use super::ffi::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};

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
}

impl Category {
    pub const ALL: [Category; 4] = [Category::Error, Category::Warning, Category::Solver, Category::All];

    /// The category's name in the modelDescription.
    pub fn name(self) -> &'static str {
        match self {
            Category::Error => "logStatusError",
            Category::Warning => "logStatusWarning",
            Category::Solver => "logSolver",
            Category::All => "logAll",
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

impl Level {
    fn status(self) -> fmi2Status {
        use super::ffi::*;
        match self {
            Level::Ok => fmi2Status_fmi2OK,
            Level::Warning => fmi2Status_fmi2Warning,
            Level::Discard => fmi2Status_fmi2Discard,
            Level::Error => fmi2Status_fmi2Error,
        }
    }
}

/// The environment's logger callback plus the filter of categories.
pub struct Logger {
    callback: fmi2CallbackLogger,
    environment: fmi2ComponentEnvironment,
    instance_name: CString,
    enabled: u8,
    logging_on_at_instantiate: bool,
}

// SAFETY: the callback and its environment pointer are handed to us by the importer for this
// instance; the FMI standard has the importer call one instance from one thread at a time, and
// a logger callback must be callable from whichever thread calls the instance.
unsafe impl Send for Logger {}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger").field("instance_name", &self.instance_name).field("enabled", &self.enabled).finish()
    }
}

impl Logger {
    /// A logger for an instance; `callback` may be None (messages are dropped).
    pub fn new(callback: fmi2CallbackLogger, environment: fmi2ComponentEnvironment, instance_name: &str, logging_on: bool) -> Logger {
        let mut l =
            Logger { callback, environment, instance_name: to_cstring(instance_name), enabled: 0, logging_on_at_instantiate: logging_on };
        l.reset();
        l
    }

    /// A logger that drops every message (for instances driven from Rust).
    pub fn silent(instance_name: &str) -> Logger {
        Logger::new(None, std::ptr::null_mut(), instance_name, false)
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
        self.instance_name.to_str().unwrap_or("")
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
        self.callback.is_some() && (category == Category::Error || self.enabled & category.bit() != 0)
    }

    /// Deliver a message.
    pub fn log(&self, level: Level, category: Category, message: &str) {
        if !self.enabled(category) {
            return;
        }
        let Some(callback) = self.callback else { return };
        let msg = to_cstring(message);
        let cat = to_cstring(category.name());
        const FORMAT: &[u8] = b"%s\0";
        // SAFETY: the importer gave us this logger for this instance. Every pointer passed is a
        // valid NUL-terminated string that outlives the call, and the message is passed as the
        // argument of a "%s" format, as the variadic C signature expects.
        unsafe {
            callback(
                self.environment,
                self.instance_name.as_ptr(),
                level.status(),
                cat.as_ptr(),
                FORMAT.as_ptr() as *const c_char,
                msg.as_ptr(),
            );
        }
    }
}

/// A C string of `s` with any interior NUL replaced.
fn to_cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).unwrap_or_default()
}
