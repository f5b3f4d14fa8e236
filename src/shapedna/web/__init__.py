"""The web service and page (``shapedna serve``; extra ``web``): upload a part, see its spectrum, its nearest
matches with the identification verdict, its eigenfunctions in 3-D and the collection's map.

:class:`ServiceConfig` holds the flags, :class:`~shapedna.web.service.Service` the store, the jobs and the
viewer's files, :func:`create_app` the FastAPI application; computations run in worker processes
(:mod:`shapedna.web.jobs`, :mod:`shapedna.web.worker`), and uploads are checked in :mod:`shapedna.web.uploads`.
"""

from .app import CONTENT_SECURITY_POLICY, create_app
from .service import Service, ServiceConfig

__all__ = ["CONTENT_SECURITY_POLICY", "Service", "ServiceConfig", "create_app"]
