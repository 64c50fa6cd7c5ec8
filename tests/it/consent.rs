//! Invitations, consent forms as data and withdrawal of consent, through the command line: a
//! consent form is added, journeys declare it, a release lists it per record; one volunteer
//! withdraws; the next release leaves them out, `release diff` and `release show` name the
//! withdrawn records, and an export of the first release leaves them out unless
//! `--include-withdrawn`.

use std::fs;
use std::path::Path;

use curator_testdata::journey::{JourneySpec, write_journey_folder};
use serde_json::Value;

use crate::support::*;

const FORM: &str = "# Consent to take part in RSM\n\nI agree that my journeys are published.\n";

fn journey(root: &Path, seed: u64, pass: u32, volunteer: &str) -> std::path::PathBuf {
    let spec = JourneySpec {
        seed,
        corridor: "C1".into(),
        pass,
        device: "nexus4".into(),
        volunteer: volunteer.into(),
        consent: "rsm-consent-v2".into(),
        corridor_length_m: 6.0,
        ..JourneySpec::default()
    };
    let folder = root.join(format!("journeys/C1-P{pass:02}"));
    write_journey_folder(&folder, &spec).unwrap();
    folder
}

fn release(store: &Path, version: &str) -> Value {
    json_of(&run_expecting(
        curator(store).args([
            "release",
            "create",
            "--dataset",
            "rsm",
            "--version",
            version,
            "--notes",
            "n",
            "--by",
            "mia",
            "--json",
        ]),
        0,
    ))
}

/// The folders of the service's download of rsm-1.0.0 as `rsm-loo`, and the records the
/// service says have been withdrawn from it.
fn downloaded_folds(store: &Path) -> (Vec<String>, Value) {
    let server = crate::server::Server::start(store, &[]);
    let shown: Value = crate::server::client()
        .get(format!("{}/api/v1/releases/rsm-1.0.0", server.url))
        .send()
        .unwrap()
        .json()
        .unwrap();
    let response = crate::server::client()
        .get(format!(
            "{}/api/v1/releases/rsm-1.0.0/exports/rsm-loo",
            server.url
        ))
        .send()
        .unwrap();
    assert_eq!(response.status(), 200);
    let dir = tempfile::tempdir().unwrap();
    let tar = dir.path().join("export.tar");
    fs::write(&tar, response.bytes().unwrap()).unwrap();
    drop(server);
    let listed = std::process::Command::new("tar")
        .arg("-tf")
        .arg(&tar)
        .output()
        .unwrap();
    assert!(listed.status.success());
    let mut folds: Vec<String> = String::from_utf8(listed.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("rsm-1.0.0-rsm-loo/splits/"))
        .filter_map(|l| l.split('/').next())
        .filter(|f| !f.is_empty())
        .map(str::to_owned)
        .collect();
    folds.sort();
    folds.dedup();
    (folds, shown["withdrawn"].clone())
}

fn export_of(store: &Path, out: &Path, extra: &[&str]) -> Value {
    json_of(&run_expecting(
        curator(store)
            .args(["export", "rsm-1.0.0", "--benchmark", "rsm-loo", "--json"])
            .args(extra)
            .arg("--out")
            .arg(out),
        0,
    ))
}

#[test]
fn consent_forms_releases_and_withdrawal() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let store = root.join("store");
    run_expecting(curator(&store).arg("init"), 0);

    // Consent forms: versioned, never changed, never empty.
    let form = root.join("form.md");
    fs::write(&form, FORM).unwrap();
    let added = run_expecting(
        curator(&store)
            .args([
                "consent",
                "add",
                "--dataset",
                "rsm",
                "--version",
                "rsm-consent-v2",
            ])
            .arg(&form),
        0,
    );
    let sha = curator_schema::Sha256::of_bytes(FORM.as_bytes()).to_hex();
    assert!(stdout(&added).contains(&sha), "{}", stdout(&added));
    let again = run_expecting(
        curator(&store)
            .args([
                "consent",
                "add",
                "--dataset",
                "rsm",
                "--version",
                "rsm-consent-v2",
            ])
            .arg(&form),
        1,
    );
    assert!(
        stderr(&again).contains("exists already"),
        "{}",
        stderr(&again)
    );
    let empty = root.join("empty.md");
    fs::write(&empty, "\n").unwrap();
    let refused = run_expecting(
        curator(&store)
            .args(["consent", "add", "--dataset", "rsm", "--version", "rsm-v3"])
            .arg(&empty),
        1,
    );
    assert!(
        stderr(&refused).contains("empty.md") && stderr(&refused).contains("empty"),
        "{}",
        stderr(&refused)
    );
    let missing = run_expecting(
        curator(&store)
            .args(["consent", "add", "--dataset", "rsm", "--version", "rsm-v3"])
            .arg(root.join("nowhere.md")),
        1,
    );
    assert!(
        stderr(&missing).contains("nowhere.md"),
        "{}",
        stderr(&missing)
    );
    let forms = json_lines(&stdout(&run_expecting(
        curator(&store).args(["consent", "list", "--json"]),
        0,
    )));
    assert_eq!(forms.len(), 1);
    assert_eq!(forms[0]["version"], "rsm-consent-v2");
    assert_eq!(forms[0]["sha256"], sha);

    // Three journeys, two by w01 and one by w02, each declaring the form.
    let dirs: Vec<_> = [(1, "w01"), (2, "w02"), (3, "w01")]
        .iter()
        .map(|&(pass, v)| journey(root, 60 + u64::from(pass), pass, v))
        .collect();
    run_expecting(curator(&store).args(["ingest", "journey"]).args(&dirs), 0);
    let corridors = root.join("corridors.csv");
    fs::write(&corridors, "corridor,length_m\nC1,6.0\n").unwrap();
    run_expecting(
        curator(&store)
            .args(["ingest", "corridors"])
            .arg(&corridors),
        0,
    );
    run_expecting(curator(&store).args(["align", "all", "--json"]), 0);
    let shown = json_of(&run_expecting(
        curator(&store).args(["consent", "show", "w02", "--json"]),
        0,
    ));
    assert_eq!(shown["records"][0]["channel"], "declared");
    assert_eq!(shown["records"][0]["declared_in"], "journey.toml");
    assert_eq!(shown["records"][0]["form_sha256"], sha);
    assert!(shown["withdrawal"].is_null());

    for c in json_lines(&stdout(&run_expecting(
        curator(&store).args(["review", "list", "--json"]),
        0,
    ))) {
        let id = c["id"].as_i64().unwrap().to_string();
        run_expecting(
            curator(&store).args(["review", "accept", &id, "--by", "mia"]),
            0,
        );
    }
    release(&store, "1.0.0");
    let first = json_of(&run_expecting(
        curator(&store).args(["release", "show", "rsm-1.0.0", "--json"]),
        0,
    ));
    assert_eq!(first["journeys"], 3);
    for c in first["contributions"].as_array().unwrap() {
        assert_eq!(c["consent"], "rsm-consent-v2");
        assert_eq!(c["consent_sha256"], sha);
    }
    assert_eq!(first["withdrawn"], serde_json::json!([]));

    // The service's download of the first release, before anyone withdraws.
    let (folds, withdrawn) = downloaded_folds(&store);
    assert_eq!(folds, ["C1-P01", "C1-P02", "C1-P03"]);
    assert_eq!(withdrawn, serde_json::json!([]));

    // A fourth journey by w02 waits for review when they withdraw.
    let late = journey(root, 70, 4, "w02");
    run_expecting(curator(&store).args(["ingest", "journey"]).arg(&late), 0);
    let unknown = run_expecting(curator(&store).args(["volunteer", "withdraw", "nobody"]), 1);
    assert!(
        stderr(&unknown).contains("no volunteer \"nobody\""),
        "{}",
        stderr(&unknown)
    );
    let withdrawn = run_expecting(
        curator(&store).args([
            "volunteer",
            "withdraw",
            "w02",
            "--reason",
            "asked by e-mail",
            "--by",
            "mia",
        ]),
        0,
    );
    assert!(
        stdout(&withdrawn).contains("rejected their pending contribution"),
        "{}",
        stdout(&withdrawn)
    );
    let twice = run_expecting(curator(&store).args(["volunteer", "withdraw", "w02"]), 1);
    assert!(stderr(&twice).contains("already"), "{}", stderr(&twice));
    let pending: Vec<Value> = json_lines(&stdout(&run_expecting(
        curator(&store).args(["review", "list", "--json"]),
        0,
    )))
    .into_iter()
    .filter(|c| {
        c["summary"]
            .as_str()
            .unwrap()
            .starts_with("journey C1 pass 4 ")
    })
    .collect();
    assert_eq!(pending[0]["state"], "rejected");
    assert_eq!(pending[0]["reason"], "the volunteer withdrew their consent");
    let shown = json_of(&run_expecting(
        curator(&store).args(["consent", "show", "w02", "--json"]),
        0,
    ));
    assert_eq!(shown["withdrawal"]["recorded_by"], "mia");
    assert_eq!(
        shown["records"].as_array().unwrap().len(),
        2,
        "nothing is deleted"
    );

    // Records a maintainer ingests for w02 afterwards are kept, in a rejected contribution.
    let later = journey(root, 71, 5, "w02");
    run_expecting(curator(&store).args(["ingest", "journey"]).arg(&later), 0);
    let later: Vec<Value> = json_lines(&stdout(&run_expecting(
        curator(&store).args(["review", "list", "--json"]),
        0,
    )))
    .into_iter()
    .filter(|c| {
        c["summary"]
            .as_str()
            .unwrap()
            .starts_with("journey C1 pass 5 ")
    })
    .collect();
    assert_eq!(later[0]["state"], "rejected");
    assert_eq!(later[0]["reason"], "the volunteer withdrew their consent");

    // The next release leaves w02 out, and says why.
    release(&store, "1.1.0");
    let second = json_of(&run_expecting(
        curator(&store).args(["release", "show", "rsm-1.1.0", "--json"]),
        0,
    ));
    assert_eq!(second["journeys"], 2);
    let reasons: Vec<&str> = second["left_out"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["reason"].as_str().unwrap())
        .collect();
    assert_eq!(reasons, ["the volunteer withdrew their consent"]);

    let diff = json_of(&run_expecting(
        curator(&store).args(["release", "diff", "rsm-1.0.0", "rsm-1.1.0", "--json"]),
        0,
    ));
    assert_eq!(diff["withdrawn"], serde_json::json!(["C1-P02"]));
    let text = stdout(&run_expecting(
        curator(&store).args(["release", "diff", "rsm-1.0.0", "rsm-1.1.0"]),
        0,
    ));
    assert!(
        text.contains("withdrawn: 1 record(s)") && text.contains("C1-P02"),
        "{text}"
    );
    let show = stdout(&run_expecting(
        curator(&store).args(["release", "show", "rsm-1.0.0"]),
        0,
    ));
    assert!(
        show.contains("withdrawn since") && show.contains("C1-P02"),
        "{show}"
    );
    let first = json_of(&run_expecting(
        curator(&store).args(["release", "show", "rsm-1.0.0", "--json"]),
        0,
    ));
    assert_eq!(first["withdrawn"], serde_json::json!(["C1-P02"]));

    // The download built before the withdrawal is not served after it.
    let (folds, withdrawn) = downloaded_folds(&store);
    assert_eq!(folds, ["C1-P01", "C1-P03"]);
    assert_eq!(withdrawn, serde_json::json!(["C1-P02"]));

    // An export of the first release leaves the withdrawn journey out, and says so; the
    // maintainers' audit keeps it.
    let out = root.join("exports/without");
    let summary = export_of(&store, &out, &[]);
    assert_eq!(
        summary["withdrawn"]["records"],
        serde_json::json!(["C1-P02"])
    );
    assert_eq!(summary["withdrawn"]["included"], false);
    assert!(out.join("splits/C1-P01").is_dir());
    assert!(!out.join("splits/C1-P02").exists());
    let card = fs::read_to_string(out.join("README.md")).unwrap();
    assert!(card.contains("withdrew their consent"), "{card}");
    let text = stdout(&run_expecting(
        curator(&store)
            .args(["export", "rsm-1.0.0", "--benchmark", "rsm-loo", "--out"])
            .arg(root.join("exports/text")),
        0,
    ));
    assert!(
        text.contains("withdrew their consent are left out: C1-P02"),
        "{text}"
    );
    let audit = root.join("exports/audit");
    let summary = export_of(&store, &audit, &["--include-withdrawn"]);
    assert_eq!(summary["withdrawn"]["included"], true);
    assert!(audit.join("splits/C1-P02").is_dir());
}

#[test]
fn invitations_are_made_listed_and_revoked() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let created = run_expecting(
        curator(&store).args([
            "invite",
            "create",
            "--dataset",
            "short",
            "--uses",
            "2",
            "--expires",
            "7d",
            "--base-url",
            "http://127.0.0.1:8080/",
        ]),
        0,
    );
    let text = stdout(&created);
    let link = text.lines().last().unwrap();
    let code = link.strip_prefix("http://127.0.0.1:8080/join/").unwrap();
    assert!(
        code.len() == 64 && code.bytes().all(|b| b.is_ascii_hexdigit()),
        "{text}"
    );
    for file in files_under(&store) {
        let bytes = fs::read(&file).unwrap();
        assert!(
            !bytes.windows(code.len()).any(|w| w == code.as_bytes()),
            "{} holds the code",
            file.display()
        );
    }
    let listed = json_lines(&stdout(&run_expecting(
        curator(&store).args(["invite", "list", "--json"]),
        0,
    )));
    assert_eq!(listed.len(), 1);
    assert_eq!(listed[0]["state"], "open");
    assert_eq!(listed[0]["max_uses"], 2);
    assert_eq!(listed[0]["dataset"], "short");
    assert!(!serde_json::to_string(&listed).unwrap().contains(code));

    let id = listed[0]["invitation_id"].as_i64().unwrap().to_string();
    run_expecting(curator(&store).args(["invite", "revoke", &id]), 0);
    let listed = stdout(&run_expecting(curator(&store).args(["invite", "list"]), 0));
    assert!(listed.contains("revoked"), "{listed}");
    let missing = run_expecting(curator(&store).args(["invite", "revoke", "99"]), 1);
    assert!(
        stderr(&missing).contains("no invitation 99"),
        "{}",
        stderr(&missing)
    );

    for (flag, value, expected) in [
        ("--expires", "7w", "--expires \"7w\""),
        ("--uses", "0", "--uses 0"),
    ] {
        let refused = run_expecting(
            curator(&store).args(["invite", "create", "--dataset", "rsm", flag, value]),
            1,
        );
        assert!(stderr(&refused).contains(expected), "{}", stderr(&refused));
    }
    let dataset = run_expecting(
        curator(&store).args(["invite", "create", "--dataset", "mnist"]),
        2,
    );
    assert!(
        stderr(&dataset).contains("rsm or short"),
        "{}",
        stderr(&dataset)
    );
}
