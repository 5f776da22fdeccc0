//! `lbcs eval --stdin`: every input line gets one output line, whatever its bytes, and a bad line
//! ends only itself, with an error that names it.

mod common;

use std::io::Write;
use std::process::{Output, Stdio};

use common::{assert_exit, command, stdout};
use serde_json::Value;

/// The longest line `--stdin` takes, without its newline.
const MAX_LINE: usize = 1 << 20;

/// A state of paper-rp3 inside the domain.
const STATE: &str = r#"{"theta":0.9,"r":[1,1,1]}"#;

/// `lbcs eval --builtin paper-rp3 --stdin` with `input` on its stdin.
fn eval_stdin(input: &[u8]) -> Output {
    let mut child = command(&["eval", "--builtin", "paper-rp3", "--stdin"])
        .stdin(Stdio::piped())
        .spawn()
        .expect("run lbcs");
    let mut stdin = child.stdin.take().unwrap();
    // The child may answer (and exit) before all of a long input is written: write from a thread.
    let input = input.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&input);
    });
    let output = child.wait_with_output().unwrap();
    writer.join().unwrap();
    output
}

/// The output lines, each parsed as JSON.
fn answers(output: &Output) -> Vec<Value> {
    stdout(output)
        .lines()
        .map(|line| serde_json::from_str(line).expect("a JSON line"))
        .collect()
}

/// `STATE` padded with spaces (JSON whitespace) to `len` bytes.
fn padded(len: usize) -> String {
    STATE.to_owned() + &" ".repeat(len - STATE.len())
}

fn assert_evaluated(answer: &Value) {
    assert!(answer["L"].is_number(), "{answer}");
}

fn assert_error(answer: &Value, kind: &str, line: usize) {
    assert_eq!(answer["error"]["kind"], kind, "{answer}");
    let message = answer["error"]["message"].as_str().unwrap();
    assert!(
        message.starts_with(&format!("stdin line {line}: ")),
        "{message}"
    );
}

#[test]
fn a_line_that_is_not_utf8_is_answered_and_the_stream_goes_on() {
    let mut input = format!("{STATE}\n{STATE}").into_bytes();
    input.push(0xff);
    input.extend(format!("\n{STATE}\n").bytes());
    let output = eval_stdin(&input);
    assert_exit(&output, 1);
    let answers = answers(&output);
    assert_eq!(answers.len(), 3, "{answers:?}");
    assert_evaluated(&answers[0]);
    assert_error(&answers[1], "encoding", 2);
    assert!(
        answers[1]["error"]["message"]
            .as_str()
            .unwrap()
            .contains("UTF-8")
    );
    assert_evaluated(&answers[2]);
}

#[test]
fn a_line_over_the_limit_is_answered_skipped_and_the_stream_goes_on() {
    let input = format!(
        "{}\n{}\n{STATE}\n",
        padded(MAX_LINE + 1),
        "x".repeat(5 * MAX_LINE)
    );
    let output = eval_stdin(input.as_bytes());
    assert_exit(&output, 1);
    let answers = answers(&output);
    assert_eq!(answers.len(), 3, "{answers:?}");
    assert_error(&answers[0], "too_long", 1);
    assert!(
        answers[0]["error"]["message"]
            .as_str()
            .unwrap()
            .contains("longer than 1048576 bytes")
    );
    assert_error(&answers[1], "too_long", 2);
    assert_evaluated(&answers[2]);
}

#[test]
fn a_line_of_exactly_the_limit_is_a_state_with_or_without_its_newline() {
    // The limit bounds the line, not its `\r\n` or `\n`.
    let input = format!(
        "{}\r\n{}\n{}",
        padded(MAX_LINE),
        padded(MAX_LINE),
        padded(MAX_LINE)
    );
    let output = eval_stdin(input.as_bytes());
    assert_exit(&output, 0);
    let answers = answers(&output);
    assert_eq!(answers.len(), 3, "{answers:?}");
    answers.iter().for_each(assert_evaluated);
    // One byte more, with either ending, is too long.
    let input = format!("{}\r\n{}\n", padded(MAX_LINE + 1), padded(MAX_LINE + 1));
    let over = self::answers(&eval_stdin(input.as_bytes()));
    assert_error(&over[0], "too_long", 1);
    assert_error(&over[1], "too_long", 2);
}

#[test]
fn each_blank_line_is_answered_so_output_lines_match_input_lines() {
    let input = format!("{STATE}\n\n  \r\n{STATE}\n");
    let output = eval_stdin(input.as_bytes());
    assert_exit(&output, 1);
    let answers = answers(&output);
    assert_eq!(answers.len(), 4, "{answers:?}");
    assert_evaluated(&answers[0]);
    assert_error(&answers[1], "parse", 2);
    assert_error(&answers[2], "parse", 3);
    assert!(
        answers[1]["error"]["message"]
            .as_str()
            .unwrap()
            .contains("blank")
    );
    assert_evaluated(&answers[3]);
}

#[test]
fn a_state_must_be_a_json_object() {
    let input = format!("[0.9,[1,1,1]]\n  [0.9, [1, 1, 1]]\n{STATE}\n");
    let output = eval_stdin(input.as_bytes());
    assert_exit(&output, 1);
    let answers = answers(&output);
    assert_eq!(answers.len(), 3, "{answers:?}");
    for (i, answer) in answers[..2].iter().enumerate() {
        assert_error(answer, "parse", i + 1);
        let message = answer["error"]["message"].as_str().unwrap();
        assert!(message.contains("not a JSON object"), "{message}");
    }
    assert_evaluated(&answers[2]);
}

#[test]
fn every_error_names_its_input_line() {
    // The wrong number of links, a link past its extension barrier (r_max = 2.5), and a parse
    // error: each message starts with its line, as the errors of lines that are not states do.
    let input = format!(
        "{STATE}\n{}\n{}\n{{\"theta\":0.9}}\n",
        r#"{"theta":0.9,"r":[1,1]}"#, r#"{"theta":0.9,"r":[1,1,2.6]}"#
    );
    let output = eval_stdin(input.as_bytes());
    assert_exit(&output, 1);
    let answers = answers(&output);
    assert_eq!(answers.len(), 4, "{answers:?}");
    assert_evaluated(&answers[0]);
    assert_error(&answers[1], "link_count", 2);
    assert_error(&answers[2], "extension", 3);
    assert_error(&answers[3], "parse", 4);
}

#[test]
fn a_field_that_cannot_be_read_is_named() {
    let input = concat!(
        r#"{"theta":"x","r":[1,1,1]}"#,
        "\n",
        r#"{"theta":0.9,"r":[1,1e999,1]}"#,
        "\n",
        r#"{"theta":0.9,"r":[1,1,1],"extra":1}"#,
        "\n",
    );
    let output = eval_stdin(input.as_bytes());
    assert_exit(&output, 1);
    let answers = answers(&output);
    assert_eq!(answers.len(), 3, "{answers:?}");
    for (line, (answer, field)) in answers.iter().zip(["theta", "r[1]", "extra"]).enumerate() {
        assert_error(answer, "parse", line + 1);
        let message = answer["error"]["message"].as_str().unwrap();
        assert!(message.contains(&format!(": {field}: ")), "{message}");
    }
}
