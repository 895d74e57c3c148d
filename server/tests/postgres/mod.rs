//! A real PostgreSQL server for the tests, started by the test itself and stopped when dropped:
//! a fresh cluster in a temporary folder (`initdb`), listening on 127.0.0.1 at a free port,
//! trust authentication for the user `lantern` (nothing outside the machine can reach it).
//!
//! The server binaries are Debian's `postgresql` package (`/usr/lib/postgresql/<version>/bin`;
//! `.ci/run` installs it), or the folder `LANTERN_PG_BIN` names. Without them the test fails,
//! saying so: a skipped test would pass unseen.
//!
//! PostgreSQL refuses to run as root, and CI runs as root: then the server runs as another user
//! (`postgres`, which the package creates, else `nobody`) through `runuser`, and its folder is
//! handed to that user. As any other user it runs as that user, directly.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub struct Postgres {
    dir: tempfile::TempDir,
    bin: PathBuf,
    /// The user the server runs as when the tests run as root.
    run_as: Option<String>,
    pub port: u16,
}

/// The folder of `initdb` and `pg_ctl`.
fn bin_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("LANTERN_PG_BIN") {
        return PathBuf::from(dir);
    }
    let mut found: Vec<(u32, PathBuf)> = std::fs::read_dir("/usr/lib/postgresql")
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let version = e.file_name().to_string_lossy().parse::<u32>().ok()?;
            let bin = e.path().join("bin");
            bin.join("initdb").exists().then_some((version, bin))
        })
        .collect();
    found.sort();
    match found.pop() {
        Some((_, bin)) => bin,
        None => panic!(
            "PostgreSQL server binaries not found: no /usr/lib/postgresql/*/bin/initdb and no LANTERN_PG_BIN. \
             Install Debian's `postgresql` package (`apt-get install -y postgresql`, as .ci/run does): \
             these tests run against a real PostgreSQL"
        ),
    }
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

fn user_exists(name: &str) -> bool {
    Command::new("id")
        .arg("-u")
        .arg(name)
        .output()
        .is_ok_and(|o| o.status.success())
}

fn free_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("a free port");
    listener.local_addr().expect("port").port()
}

impl Postgres {
    /// initdb, then pg_ctl start; panics naming what failed.
    pub fn start() -> Postgres {
        let bin = bin_dir();
        let dir = tempfile::tempdir().expect("temp dir");
        let run_as = is_root().then(|| if user_exists("postgres") { "postgres" } else { "nobody" }.to_string());
        let home = dir.path().join("pg");
        std::fs::create_dir(&home).expect("postgres folder");
        if let Some(user) = &run_as {
            // The temporary folder is root's (0700): the server's user must reach its own folder.
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).expect("chmod");
            let chown = Command::new("chown").arg(user).arg(&home).status().expect("chown");
            assert!(chown.success(), "chown {user} {}", home.display());
        }
        let mut pg = Postgres {
            dir,
            bin,
            run_as,
            port: 0,
        };
        let data = home.join("data");
        pg.run(
            "initdb",
            &[
                "-D".as_ref(),
                data.as_os_str(),
                "-U".as_ref(),
                "lantern".as_ref(),
                "--auth=trust".as_ref(),
                "-E".as_ref(),
                "UTF8".as_ref(),
                "--no-sync".as_ref(),
            ],
        );
        // A port taken between our look and the server's bind: try another.
        for _ in 0..5 {
            let port = free_port();
            let options = format!(
                "-c listen_addresses=127.0.0.1 -p {port} -k {} -c max_connections=200",
                home.display()
            );
            let ok = pg.try_run(
                "pg_ctl",
                &[
                    "-D".as_ref(),
                    data.as_os_str(),
                    "-l".as_ref(),
                    home.join("log").as_os_str(),
                    "-w".as_ref(),
                    "-o".as_ref(),
                    options.as_ref(),
                    "start".as_ref(),
                ],
            );
            if ok {
                pg.port = port;
                return pg;
            }
        }
        let log = std::fs::read_to_string(home.join("log")).unwrap_or_default();
        panic!("PostgreSQL did not start:\n{log}");
    }

    fn command(&self, program: &str, args: &[&std::ffi::OsStr]) -> Command {
        let path = self.bin.join(program);
        let mut command = match &self.run_as {
            Some(user) => {
                let mut c = Command::new("runuser");
                c.arg("-u").arg(user).arg("--").arg(&path);
                c
            }
            None => Command::new(&path),
        };
        command.args(args);
        command
    }

    fn try_run(&self, program: &str, args: &[&std::ffi::OsStr]) -> bool {
        let out = self
            .command(program, args)
            .output()
            .unwrap_or_else(|e| panic!("running {program}: {e}"));
        out.status.success()
    }

    fn run(&self, program: &str, args: &[&std::ffi::OsStr]) {
        let out = self
            .command(program, args)
            .output()
            .unwrap_or_else(|e| panic!("running {program}: {e}"));
        assert!(
            out.status.success(),
            "{program} failed: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// The URL of database `name` on this server.
    pub fn url(&self, name: &str) -> String {
        format!("postgres://lantern@127.0.0.1:{}/{name}", self.port)
    }

    /// Creates database `name`; its URL.
    pub async fn create_database(&self, name: &str) -> String {
        use sqlx::Connection;
        let mut admin = sqlx::PgConnection::connect(&self.url("postgres"))
            .await
            .expect("connecting to the test PostgreSQL");
        sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
            .execute(&mut admin)
            .await
            .expect("CREATE DATABASE");
        admin.close().await.expect("close");
        self.url(name)
    }

    pub fn dir(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for Postgres {
    fn drop(&mut self) {
        let data = self.dir.path().join("pg").join("data");
        let _ = self
            .command(
                "pg_ctl",
                &[
                    "-D".as_ref(),
                    data.as_os_str(),
                    "-m".as_ref(),
                    "immediate".as_ref(),
                    "-w".as_ref(),
                    "stop".as_ref(),
                ],
            )
            .output();
    }
}
