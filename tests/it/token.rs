//! `curator token`: a token is printed once, alone on the last line, and only its hash is kept.

use crate::support::*;

#[test]
fn a_token_is_shown_once_listed_without_its_secret_and_revoked() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let created = run_expecting(
        curator(&store).args(["token", "create", "--role", "volunteer", "--name", "v07"]),
        0,
    );
    let text = stdout(&created);
    let token = text.lines().last().unwrap().to_string();
    assert!(token.starts_with("cur_") && token.len() == 68, "{text}");
    let again = run_expecting(
        curator(&store).args(["token", "create", "--role", "maintainer", "--name", "mia"]),
        0,
    );
    assert_ne!(stdout(&again).lines().last().unwrap(), token);

    let list = stdout(&run_expecting(
        curator(&store).args(["token", "list", "--json"]),
        0,
    ));
    let tokens = json_lines(&list);
    assert_eq!(tokens.len(), 2);
    assert_eq!(tokens[0]["role"], "volunteer");
    assert!(!list.contains(&token), "the list shows a token: {list}");
    for file in files_under(&store) {
        let bytes = std::fs::read(&file).unwrap();
        assert!(
            !bytes.windows(token.len()).any(|w| w == token.as_bytes()),
            "{} holds the token",
            file.display()
        );
    }

    let taken = run_expecting(
        curator(&store).args(["token", "create", "--role", "maintainer", "--name", "v07"]),
        1,
    );
    assert!(
        stderr(&taken).contains("exists already"),
        "{}",
        stderr(&taken)
    );
    let role = run_expecting(
        curator(&store).args(["token", "create", "--role", "admin", "--name", "x"]),
        1,
    );
    assert!(stderr(&role).contains("volunteer or maintainer"));
    run_expecting(curator(&store).args(["token", "revoke", "v07"]), 0);
    let list = stdout(&run_expecting(curator(&store).args(["token", "list"]), 0));
    assert!(list.contains("v07") && list.contains("revoked"), "{list}");
    let missing = run_expecting(curator(&store).args(["token", "revoke", "nobody"]), 1);
    assert!(stderr(&missing).contains("no token named"));
}

/// A running service keeps the store's writer lock, but tokens are read afresh on every
/// request: `token create` and `revoke` work beside it, and take effect at once.
#[test]
fn tokens_are_made_and_revoked_while_the_service_runs() {
    use crate::server::{Server, client, token};
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let server = Server::start(&store, &[]);
    // Other writers still wait for the service to stop.
    let refused = run_expecting(curator(&store).args(["settings", "reset"]), 1);
    assert!(stderr(&refused).contains("in use"), "{}", stderr(&refused));

    let mia = token(&store, "maintainer", "mia");
    let http = client();
    let me = |token: &str| {
        http.get(format!("{}/api/v1/me", server.url))
            .bearer_auth(token)
            .send()
            .unwrap()
    };
    let answer: serde_json::Value = me(&mia).json().unwrap();
    assert_eq!(answer["name"], "mia", "{answer}");
    assert_eq!(answer["role"], "maintainer", "{answer}");
    run_expecting(curator(&store).args(["token", "revoke", "mia"]), 0);
    assert_eq!(me(&mia).status(), 401);
}
