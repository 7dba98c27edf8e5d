"""Property-based tests of the API against its own OpenAPI schema (schemathesis): no
request schemathesis makes gets a server error, an undocumented status or an answer
the schema does not describe, and requests that break the schema are refused.

One check is left out, positive_data_acceptance (a schema-valid request must be
accepted): a game's model name must be one the models folder holds, a run's episodes
fit its problem and an id an existing game, and those refusals are documented 400
and 404 answers, which the other checks hold to the schema.
"""

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import positive_data_acceptance

from qlearn.web.app import create_app

schema = schemathesis.openapi.from_asgi("/openapi.json", create_app())


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_error_and_no_schema_violation(case):
    case.call_and_validate(excluded_checks=[positive_data_acceptance])
