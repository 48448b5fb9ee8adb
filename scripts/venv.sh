# Sourced by the scripts: the virtual environment deltaest is installed into. The active one
# ($VIRTUAL_ENV) if any, else $DELTAEST_VENV, else .venv/ in the repository.
DELTAEST_VENV=${VIRTUAL_ENV:-${DELTAEST_VENV:-$PWD/.venv}}
DELTAEST_PYTHON=$DELTAEST_VENV/bin/python
export DELTAEST_VENV DELTAEST_PYTHON
