//! `amca completions SHELL` and `amca man DIR`: the command line described for the shell
//! (clap_complete) and for `man` (clap_mangen), both from the one clap definition.

use crate::Failure;
use clap::CommandFactory;
use std::path::PathBuf;

/// `amca completions`.
#[derive(clap::Args)]
#[command(after_help = "Install, e.g.:\n  \
    bash: amca completions bash > ~/.local/share/bash-completion/completions/amca\n  \
    zsh:  amca completions zsh > ~/.zfunc/_amca   (with fpath+=~/.zfunc before compinit)\n  \
    fish: amca completions fish > ~/.config/fish/completions/amca.fish")]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

/// Prints the completion script.
pub fn completions(a: &CompletionsArgs) -> Result<(), Failure> {
    let mut script = Vec::new();
    clap_complete::generate(a.shell, &mut crate::Cli::command(), "amca", &mut script);
    crate::out(&String::from_utf8_lossy(&script))
}

/// `amca man`.
#[derive(clap::Args)]
#[command(
    after_help = "Read one without installing: man -l DIR/amca.1; install: copy DIR/*.1 \
    into a man1 folder of your MANPATH (e.g. ~/.local/share/man/man1). `cargo xtask man` \
    writes them into target/man."
)]
pub struct ManArgs {
    /// The folder to write into (created if needed; pages of the same name are replaced).
    out: PathBuf,
}

/// The man pages: (file name, roff text), `amca.1` first, then `amca-<command>.1` for each
/// command (help excluded), in the order of `amca --help`.
pub fn pages() -> Result<Vec<(String, Vec<u8>)>, std::io::Error> {
    let mut cmd = crate::Cli::command().disable_help_subcommand(true);
    cmd.build();
    let mut pages = Vec::new();
    let mut render = |cmd: clap::Command| -> std::io::Result<()> {
        let man = clap_mangen::Man::new(cmd)
            .source(concat!("amca ", env!("AMCA_VERSION")))
            .manual("amca manual");
        let mut text = Vec::new();
        man.render(&mut text)?;
        pages.push((man.get_filename(), text));
        Ok(())
    };
    render(cmd.clone())?;
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
        render(sub.clone())?;
    }
    Ok(pages)
}

/// Writes the man pages into the folder, each atomically (through `records`).
pub fn man(a: &ManArgs) -> Result<(), Failure> {
    let pages = pages().map_err(Failure::output)?;
    std::fs::create_dir_all(&a.out)
        .map_err(|e| Failure::output(format!("cannot create {}: {e}", a.out.display())))?;
    for (name, text) in &pages {
        let path = a.out.join(name);
        records::write_atomic(&path, text)
            .map_err(|e| Failure::output(format!("cannot write {}: {e}", path.display())))?;
    }
    say!(
        "wrote {} man pages into {} (read one: man -l {})",
        pages.len(),
        a.out.display(),
        a.out.join("amca.1").display()
    );
    Ok(())
}
