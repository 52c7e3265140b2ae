//! The `track` binary's command line: the arguments ([`args`]) and what each
//! subcommand does with them ([`commands`]). Everything here turns flags
//! into calls of the library; no tracking logic lives in this layer.

pub mod args;
pub mod commands;
