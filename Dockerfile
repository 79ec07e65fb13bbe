# Build stage: the release binary.
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --bin facegreet

# Run stage: slim Debian, non-root.
FROM debian:bookworm-slim
RUN useradd --create-home --uid 10001 facegreet
COPY --from=build /src/target/release/facegreet /usr/local/bin/facegreet
USER facegreet
WORKDIR /home/facegreet
ENTRYPOINT ["facegreet"]
CMD ["characters"]
