#!/usr/bin/env bash
# Start lcm-spy with kitt's message types: tools/spy.sh JAR [lcm-spy args...]
# Debian's /usr/bin/lcm-spy passes -Xincgc, which Java 17 refuses; start Spy directly. Spy finds
# the types through CLASSPATH; jchart2d (its manifest brings jide-oss and xmlgraphics-commons)
# draws the plots.
set -euo pipefail
jar="${1:?usage: spy.sh JAR [lcm-spy args]}"
shift
[[ -f "$jar" ]] || { echo "spy.sh: $jar not found (build first: ./kitt build)" >&2; exit 1; }
lcm_jar="$(pkg-config --variable=classpath lcm-java 2>/dev/null || true)"
lcm_jar="${lcm_jar:-/usr/share/java/lcm.jar}"
share=/usr/share/java
CLASSPATH="$jar" exec java -server -Djava.net.preferIPv4Stack=true -Xmx512m -ea \
  ${KITT_SPY_JAVA_OPTS:-} \
  -cp "$lcm_jar:$share/jchart2d.jar" \
  lcm.spy.Spy "$@"
