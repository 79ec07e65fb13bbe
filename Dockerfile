# Mirrors .ci/run's packages: nasm at build time (faster openh264), eSpeak NG at run time.
# Build stage: the release binary.
FROM rust:1-bookworm AS build
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends nasm && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release --bin facegreet

# Run stage: slim Debian, non-root.
FROM debian:bookworm-slim
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends libespeak-ng1 \
    && rm -rf /var/lib/apt/lists/* && useradd --create-home --uid 10001 facegreet
COPY --from=build /src/target/release/facegreet /usr/local/bin/facegreet
COPY --from=build /src/assets /usr/local/share/facegreet/assets
USER facegreet
WORKDIR /home/facegreet
ENTRYPOINT ["facegreet"]
CMD ["characters"]
