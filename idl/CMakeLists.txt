# The wire contract (DDS topic types and protobuf payloads) arrives with the
# distributed service; see README.md "Status".
