"""``seawatch eval tracking`` argument errors (no data needed)."""

from typer.testing import CliRunner

from seawatch.cli.eval import eval_app


def test_fusion_override_errors_name_the_problem(tmp_path):
    run = CliRunner().invoke
    bad_field = run(eval_app, ["tracking", "--autoferry", str(tmp_path),
                               "--fusion-override", '{"prior_existence_probabilty": 0.4}'])
    assert bad_field.exit_code == 2 and "prior_existence_probabilty" in bad_field.output
    bad_value = run(eval_app, ["tracking", "--autoferry", str(tmp_path),
                               "--fusion-override", '{"prior_existence_probability": 1.5}'])
    assert bad_value.exit_code == 2 and "prior_existence_probability" in bad_value.output
    not_object = run(eval_app, ["tracking", "--autoferry", str(tmp_path), "--fusion-override", "[1]"])
    assert not_object.exit_code == 2 and "JSON object" in not_object.output
    missing = run(eval_app, ["tracking", "--autoferry", str(tmp_path / "none")])
    assert missing.exit_code == 2 and "no such folder" in missing.output
