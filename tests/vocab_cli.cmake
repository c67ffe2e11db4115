# SPDX-License-Identifier: MIT
# The default vocabulary (config/vocabulary/default.vocab, scripts/make_vocabulary.sh) and
# glossy vocab words; included from tests/CMakeLists.txt (glossy_add_cli_test, the cli_vocab_log
# fixture: a lawnmower survey of the tank, seed 2, 120 s, 11 submaps).
set(default_vocab ${PROJECT_SOURCE_DIR}/config/vocabulary/default.vocab)
glossy_add_cli_test(glossy.vocab_default_info functional
  COMMAND $<TARGET_FILE:glossy> vocab info ${default_vocab}
  REGEX "\"ok\":true,\"words\":50,\"dimension\":352,\"seed\":1,\"training_descriptors\":[1-9][0-9]+")
# On a survey it was not trained on, the shipped settings and vocabulary give tens of words per
# submap (not all 50, not a handful) and a spread of GloSSy scores.
glossy_add_cli_test(glossy.vocab_default_words functional
  COMMAND $<TARGET_FILE:glossy> vocab words ${default_vocab} ${CMAKE_CURRENT_BINARY_DIR}/cli_vocab.log
  REGEX "\"submaps\":11,.*\"words_per_submap\":\\{\"min\":[0-9]+,\"median\":[1-4][0-9](\\.5)?,\"max\":[2-4][0-9]\\},\"glossy_score\":\\{\"min\":(0|0\\.[0-3][0-9]*|-?[0-9.]+e-[0-9]+),\"median\":0\\.[0-9]+,\"max\":1\\},\"dropped_keypoints\":0,")
set_tests_properties(glossy.vocab_default_words PROPERTIES FIXTURES_REQUIRED cli_vocab_log)
# The per-submap table on stderr (one row per submap: log 1, submap 10 is the last).
glossy_add_cli_test(glossy.vocab_words_table functional
  COMMAND $<TARGET_FILE:glossy> vocab words ${default_vocab} ${CMAKE_CURRENT_BINARY_DIR}/cli_vocab.log
  REGEX "log +submap +points +keypoints +descriptors +words +S_G +ms\n.*\n1 +10 +9600 +[0-9]+ +[0-9]+ +[0-9]+ +[01]\\.[0-9]+ ")
set_tests_properties(glossy.vocab_words_table PROPERTIES FIXTURES_REQUIRED cli_vocab_log)
# build takes its defaults from the configuration's features.*; the command line overrides them.
glossy_add_cli_test(glossy.vocab_build_config_defaults functional
  COMMAND $<TARGET_FILE:glossy> vocab build ${CMAKE_CURRENT_BINARY_DIR}/cli_vocab.log --words 5
          --set features.shot_radius_m=0.35 --set features.normal_radius_m=0.2 --normal-radius 0.12
          -o ${CMAKE_CURRENT_BINARY_DIR}/cli_vocab_defaults.vocab
  REGEX "\"words\":5,.*normal radius 0\\.12 m, harris radius 0\\.08 m, threshold 1e-06, shot radius 0\\.35 m")
set_tests_properties(glossy.vocab_build_config_defaults PROPERTIES FIXTURES_REQUIRED cli_vocab_log)
glossy_add_cli_test(glossy.vocab_words_usage functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> vocab words ${default_vocab}
  REGEX "words needs VOCAB and at least one LOG")
glossy_add_cli_test(glossy.vocab_words_no_output functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> vocab words ${default_vocab} x.log -o out.vocab
  REGEX "words takes no -o, --words or --seed")
glossy_add_cli_test(glossy.vocab_words_not_a_vocabulary functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> vocab words config/default.json config/default.json
  REGEX "config/default.json: byte 0: not a Glossy vocabulary")
glossy_add_cli_test(glossy.vocab_words_not_a_log functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> vocab words ${default_vocab} config/default.json
  REGEX "config/default.json: byte 0: not a Glossy log")
# The shipped vocabulary is what its one command makes now (surveys of every world under
# config/worlds/, seeds 1001+): a change of the features settings, a world or the describing code
# without rerunning scripts/make_vocabulary.sh fails here.
glossy_add_cli_test(glossy.vocab_regenerate system
  COMMAND ${CMAKE_COMMAND} -E env GLOSSY=$<TARGET_FILE:glossy>
          ${PROJECT_SOURCE_DIR}/scripts/make_vocabulary.sh ${CMAKE_CURRENT_BINARY_DIR}/regenerated.vocab
  REGEX "\"words\":50,\"seed\":1,\"dropped_keypoints\":0")
set_tests_properties(glossy.vocab_regenerate PROPERTIES TIMEOUT 600 FIXTURES_SETUP regenerated_vocab)
glossy_add_cli_test(glossy.vocab_default_is_current system
  COMMAND ${CMAKE_COMMAND} -E compare_files ${CMAKE_CURRENT_BINARY_DIR}/regenerated.vocab ${default_vocab})
set_tests_properties(glossy.vocab_default_is_current PROPERTIES FIXTURES_REQUIRED regenerated_vocab)
