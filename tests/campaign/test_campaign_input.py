"""Campaign input from outside: the name that becomes a folder, damaged result parts."""

import pytest

from campaign.spec import CampaignError, campaign_from_dict


@pytest.mark.parametrize("name", ["../../../../tmp/x", "/tmp/x", "a/b", "a\\b", "..", ".hidden", "a\nb", "a\x00b",
                                  "x" * 101])
def test_a_name_that_is_not_one_plain_folder_name_is_refused(name):
    with pytest.raises(CampaignError) as e:
        campaign_from_dict({"name": name, "samples": 1}, "c.toml")
    msg = str(e.value)
    assert msg.startswith("c.toml: name = ") and "\n" not in msg


def test_cli_refuses_an_escaping_name_before_writing_anything(tmp_path, capsys, monkeypatch):
    from campaign.cli import main as campaign_main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "c.toml").write_text('name = "../escaped"\nsamples = 1\n')
    assert campaign_main(["run", "c.toml", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "name = '../escaped'" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"] and not (tmp_path.parent / "escaped").exists()


def test_plain_names_still_load():
    assert campaign_from_dict({"name": "sweep 2026-09 v1.2", "samples": 1}, "c.toml").name == "sweep 2026-09 v1.2"
