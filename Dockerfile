# ALAN Lab in a container: the dashboard/API on :8000 and the Viser view on :8080, both bound to 0.0.0.0 inside.
FROM python:3.11-slim

# EGL/Mesa for MuJoCo's headless renderer (llvmpipe in software; a GPU host's driver is used when mounted).
RUN apt-get update \
 && apt-get install -y --no-install-recommends libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2 libglib2.0-0 \
 && rm -rf /var/lib/apt/lists/*

ENV MUJOCO_GL=egl \
    PYOPENGL_PLATFORM=egl \
    ALAN_DATA=/data \
    PYTHONUNBUFFERED=1

WORKDIR /app
# torch first and pinned, so the project's range is satisfied without pulling another build.
ARG TORCH_SPEC="torch==2.13.0"
RUN pip install --no-cache-dir "${TORCH_SPEC}"
COPY pyproject.toml README.md ./
COPY core ./core
COPY server ./server
COPY storage ./storage
COPY benchmarks ./benchmarks
COPY web ./web
RUN pip install --no-cache-dir -e .

VOLUME ["/data"]
EXPOSE 8000 8080
CMD ["alan", "serve", "--host", "0.0.0.0", "--port", "8000", "--viser-port", "8080"]
