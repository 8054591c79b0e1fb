# tests/deploy: the container image and the Kubernetes manifests (docker/, deploy/).
#   ctest --test-dir build -L deploy                  (all, including the container smoke test)
#   ctest --test-dir build -L deploy -LE container    (manifests only: a few seconds)
# Tools: kubectl (kustomize), yamllint, python3 with python3-yaml; for the smoke test a Docker
# engine or buildah, podman, runc and debootstrap (docker/smoke-test says what is missing).
find_program(MOCAP_KUBECTL kubectl)
find_program(MOCAP_YAMLLINT yamllint)
find_program(MOCAP_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(MOCAP_PYTHON3 python3)

if(MOCAP_YAMLLINT)
  add_test(NAME deploy_yamllint
    COMMAND "${MOCAP_YAMLLINT}" --strict -c "${PROJECT_SOURCE_DIR}/deploy/.yamllint"
            "${PROJECT_SOURCE_DIR}/deploy")
  set_tests_properties(deploy_yamllint PROPERTIES LABELS deploy)
else()
  message(STATUS "yamllint not found: deploy_yamllint not registered (apt-get install yamllint)")
endif()

if(MOCAP_KUBECTL AND MOCAP_PYTHON3)
  # Renders every overlay with kubectl kustomize and checks probes, drain, security, image
  # pinning, Service, PDB, Secrets, HPA and Envoy; --self_test proves each check can fail.
  add_test(NAME deploy_manifests
    COMMAND "${MOCAP_PYTHON3}" "${CMAKE_CURRENT_SOURCE_DIR}/check_manifests.py"
            --repo "${PROJECT_SOURCE_DIR}" --kubectl "${MOCAP_KUBECTL}" --self_test)
  set_tests_properties(deploy_manifests PROPERTIES LABELS deploy TIMEOUT 120)
else()
  message(STATUS "kubectl or python3 not found: deploy_manifests not registered")
endif()

if(MOCAP_PYTHON3)
  # Envoy is not in Debian: its bootstrap config (prod overlay) is checked against a schema of
  # the v1.28 API fields it uses, its references, and the stream properties of issue 7.
  add_test(NAME deploy_envoy_config
    COMMAND "${MOCAP_PYTHON3}" "${CMAKE_CURRENT_SOURCE_DIR}/check_envoy_config.py"
            --repo "${PROJECT_SOURCE_DIR}" --self_test)
  set_tests_properties(deploy_envoy_config PROPERTIES LABELS deploy TIMEOUT 60)
endif()

if(MOCAP_BUILD_SERVICE)
  # Builds the image from the source tree, runs it, streams to it with this build's client.
  # Cold (no cached base or layers) it takes minutes, reusing the host's ccache and .deb files:
  # docs/deploy.md "What a run costs". The timeout bounds a cold run whose compile misses.
  add_test(NAME deploy_container_smoke
    COMMAND "${PROJECT_SOURCE_DIR}/docker/smoke-test")
  set_tests_properties(deploy_container_smoke PROPERTIES
    LABELS "deploy;container" TIMEOUT 2400 RUN_SERIAL TRUE
    ENVIRONMENT "MOCAP_BUILD_DIR=${PROJECT_BINARY_DIR}")
endif()
