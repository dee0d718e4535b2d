"""Secrets from files (``VAR_FILE``, as Docker secrets mount them) become the variables Prefect
reads; a file that cannot be used is one clear error."""
import pytest

from services.env import SecretFileError, load_secret_files


def test_a_secret_file_sets_its_variable_without_the_trailing_newline(tmp_path, monkeypatch):
    secret = tmp_path / "auth"
    secret.write_text("admin:s3cret\n")
    monkeypatch.delenv("PREFECT_API_AUTH_STRING", raising=False)
    monkeypatch.setenv("PREFECT_API_AUTH_STRING_FILE", str(secret))
    load_secret_files()
    import os

    assert os.environ["PREFECT_API_AUTH_STRING"] == "admin:s3cret"


def test_a_missing_file_or_a_variable_set_twice_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv("PREFECT_SERVER_DATABASE_PASSWORD_FILE", str(tmp_path / "missing"))
    monkeypatch.delenv("PREFECT_SERVER_DATABASE_PASSWORD", raising=False)
    with pytest.raises(SecretFileError, match="PREFECT_SERVER_DATABASE_PASSWORD_FILE: cannot read"):
        load_secret_files()
    (tmp_path / "missing").write_text("pw")
    monkeypatch.setenv("PREFECT_SERVER_DATABASE_PASSWORD", "pw")
    with pytest.raises(SecretFileError, match="both set"):
        load_secret_files()
